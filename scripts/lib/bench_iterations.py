"""How the ring-schur iteration grows (issue: the solver), 2 ranks, against the monolithic LDLT
in the same run: the 10-particle suspension of bench-scaling refined from 128² to 384² cells,
and 10, 100 and 1000 particles on 360² cells; on the 1000-particle scene also ring-schur with
the iterative fluid solve (`-stokes_fluid_pc_type fieldsplit`).

Per scene and method: seconds per step ((wall of 1 + S steps) - (wall of 1 step)) / S (the
iterative fluid solve: the phases of one 1-step run, its set-up included), outer
iterations per coupled solve (CG on the constraints for ring-schur, FGMRES for monolithic),
fluid solves and inner fluid iterations per step, and the peak RSS per rank of the longer run.
Writes bench/solver-iterations.{md,csv}."""
import os
import re
import sys

sys.path.insert(0, os.path.dirname(__file__))
from common import ROOT, git_commit, load_average, run_with_rss, suspension, write_bench_table

WORK = os.path.join(ROOT, "out", "bench-iterations")
FIELDSPLIT = ["-stokes_fluid_pc_type", "fieldsplit"]
# The phases of a time step (run.json), without the run's set-up and output.
STEP_PHASES = ("magnetic_assembly", "magnetic_solve", "stokes_assembly", "stokes_solve", "particles")


def scenes():
    """(name, case text, steps S, particles, cells)."""
    refine = [(f"10 particles, {c}²", suspension(10, 0.1, c), 2, 10, c) for c in (128, 256, 384)]
    count = [(f"{n} particles, 360²", suspension(n, 0.1, 360), 2, n, 360) for n in (10, 100, 1000)]
    return refine + count


def with_method(name, text, method):
    """(run tag, case text) of a scene solved by `method`."""
    tag = re.sub(r"\W+", "-", name)[:24] + "-" + method
    return tag, text.rstrip() + f'\n[solver]\nstokes_method = "{method}"\n'


def summary(info, rss, s_per_step, per_step, iterations_per_solve):
    """One row's numbers: `per_step(key)` is a run.json count per time step."""
    return {
        "dofs": sum(info["dofs"].get(k, 0) for k in ("magnetic", "stokes", "multipliers")),
        "multipliers": info["dofs"].get("multipliers", 0),
        "s_per_step": s_per_step,
        "iterations_per_solve": iterations_per_solve,
        "fluid_solves_per_step": per_step("fluid_solves"),
        "fluid_iterations_per_step": per_step("fluid_iterations"),
        "peak_rss_mb": max(rss),
        "rss_kb_per_dof": sum(rss) * 1024 / sum(info["dofs"].values()),
    }


def measure(name, text, method, steps):
    """Time per step from a run of 1 and of 1 + `steps` steps."""
    tag, text = with_method(name, text, method)
    one, _ = run_with_rss(text, 2, 1, tag, WORK)
    some, rss = run_with_rss(text, 2, 1 + steps, tag, WORK)
    per = lambda key: (some[key] - one[key]) / steps
    solves = some["stokes_solves"] - one["stokes_solves"]
    its = (some["stokes_iterations"] - one["stokes_iterations"]) / max(solves, 1)
    return summary(one, rss, per("wall_s"), per, its)


def measure_first_step(name, text, method, petsc):
    """One 1-step run (for the slow iterative fluid solve): its step's phases, which include
    the fluid preconditioner's set-up, so an upper bound of a later step."""
    tag, text = with_method(name, text, method)
    one, rss = run_with_rss(text, 2, 1, tag + "-fs", WORK, petsc)
    step = sum(one["phases"].get(k, 0.0) for k in STEP_PHASES)
    its = one["stokes_iterations"] / max(one["stokes_solves"], 1)
    return summary(one, rss, step, lambda key: one[key], its)


def main():
    header = f"bench-solvers --iterations, commit {git_commit()}, 2 ranks, load average {load_average()}"
    print(header, flush=True)
    rows = []
    for name, text, steps, n, cells in scenes():
        variants = [("monolithic", ()), ("ring-schur", ())]
        if n == 1000:
            variants.append(("ring-schur", FIELDSPLIT))
        base = None
        for method, petsc in variants:
            m = (measure_first_step(name, text, method, petsc) if petsc else
                 measure(name, text, method, steps))
            base = base or m["s_per_step"]
            label = method + (" + fieldsplit fluid (first step)" if petsc else "")
            row = (name, label, f"{m['dofs']:,}", f"{m['multipliers']:,}", f"{m['s_per_step']:.2f}",
                   f"{m['s_per_step'] / base:.2f}", f"{m['iterations_per_solve']:.1f}",
                   f"{m['fluid_solves_per_step']:.1f}", f"{m['fluid_iterations_per_step']:.0f}",
                   f"{m['peak_rss_mb']:.0f}", f"{m['rss_kb_per_dof']:.2f}")
            rows.append(row)
            print(row, flush=True)
    write_bench_table("solver-iterations", header,
                      ["scene", "method", "DOFs", "multipliers", "s/step", "vs monolithic",
                       "outer iterations/solve", "fluid solves/step", "fluid iterations/step",
                       "peak RSS/rank [MB]", "RSS/DOF [KB]"],
                      ["scene", "method", "dofs", "multipliers", "s_per_step", "time_vs_monolithic",
                       "outer_iterations_per_solve", "fluid_solves_per_step",
                       "fluid_iterations_per_step", "peak_rss_mb_per_rank", "rss_kb_per_dof"], rows)


if __name__ == "__main__":
    main()
