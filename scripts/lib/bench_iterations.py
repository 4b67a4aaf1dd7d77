"""How the ring-schur iteration grows (issue: the solver), 2 ranks, against the monolithic LDLT
in the same run: the 10-particle suspension of bench-scaling refined from 128² to 384² cells,
and 10, 100 and 1000 particles on 360² cells; on the 1000-particle scene also ring-schur with
the iterative fluid solve (`-stokes_fluid_pc_type fieldsplit`).

Per scene and method: seconds per step ((wall of 1 + S steps) - (wall of 1 step)) / S (the
iterative fluid solve: the phases of one 1-step run, its set-up included), outer
iterations per coupled solve (CG on the constraints for ring-schur, FGMRES for monolithic),
fluid solves and inner fluid iterations per step, and the peak RSS per rank of the longer run.
Writes bench/solver-iterations.{md,csv}."""
import json
import os
import re
import subprocess
import sys

sys.path.insert(0, os.path.dirname(__file__))
from common import BINARY, ENV, MPIRUN, ROOT, load_average, markdown_table, write_csv
from bench_solvers import suspension

WORK = os.path.join(ROOT, "out", "bench-iterations")
FIELDSPLIT = ["-stokes_fluid_pc_type", "fieldsplit"]
# The phases of a time step (run.json), without the run's set-up and output.
STEP_PHASES = ("magnetic_assembly", "magnetic_solve", "stokes_assembly", "stokes_solve", "particles")


def scenes():
    """(name, case text, steps S, particles, cells)."""
    refine = [(f"10 particles, {c}²", suspension(10, c), 2, 10, c) for c in (128, 256, 384)]
    count = [(f"{n} particles, 360²", suspension(n, 360), 2, n, 360) for n in (10, 100, 1000)]
    return refine + count


def run(text, name, steps, petsc):
    """(run.json, peak RSS per rank [MB]) of `steps` steps on 2 ranks."""
    os.makedirs(WORK, exist_ok=True)
    case, out = os.path.join(WORK, name + ".toml"), os.path.join(WORK, f"{name}-{steps}")
    open(case, "w").write(text)
    cmd = MPIRUN + ["-n", "2", "/usr/bin/time", "-f", "RSS %M", BINARY, case, "--output", out,
                    "--force", "--steps", str(steps)] + (["--"] + petsc if petsc else [])
    r = subprocess.run(cmd, env=ENV, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"{name} failed:\n{r.stderr[-3000:]}")
    rss = [int(m) / 1024 for m in re.findall(r"RSS (\d+)", r.stderr)]
    return json.load(open(os.path.join(out, "run.json"))), rss


def measure(name, text, method, steps):
    text = text.rstrip() + f'\n[solver]\nstokes_method = "{method}"\n'
    tag = re.sub(r"\W+", "-", name)[:24] + "-" + method
    one, _ = run(text, tag, 1, [])
    some, rss = run(text, tag, 1 + steps, [])
    per = lambda key: (some[key] - one[key]) / steps
    solves = some["stokes_solves"] - one["stokes_solves"]
    return {
        "dofs": sum(one["dofs"].get(k, 0) for k in ("magnetic", "stokes", "multipliers")),
        "multipliers": one["dofs"].get("multipliers", 0),
        "s_per_step": per("wall_s"),
        "iterations_per_solve": (some["stokes_iterations"] - one["stokes_iterations"]) / max(solves, 1),
        "fluid_solves_per_step": per("fluid_solves"),
        "fluid_iterations_per_step": per("fluid_iterations"),
        "peak_rss_mb": max(rss) if rss else float("nan"),
        "rss_kb_per_dof": sum(rss) * 1024 / sum(one["dofs"].values()) if rss else float("nan"),
    }


def measure_first_step(name, text, method, petsc):
    """One 1-step run (for the slow iterative fluid solve): its step's phases, which include
    the fluid preconditioner's set-up, so an upper bound of a later step."""
    text = text.rstrip() + f'\n[solver]\nstokes_method = "{method}"\n'
    tag = re.sub(r"\W+", "-", name)[:24] + "-" + method + "-fs"
    one, rss = run(text, tag, 1, list(petsc))
    step = sum(one["phases"].get(k, 0.0) for k in STEP_PHASES)
    return {
        "dofs": sum(one["dofs"].get(k, 0) for k in ("magnetic", "stokes", "multipliers")),
        "multipliers": one["dofs"].get("multipliers", 0),
        "s_per_step": step,
        "iterations_per_solve": one["stokes_iterations"] / max(one["stokes_solves"], 1),
        "fluid_solves_per_step": one["fluid_solves"],
        "fluid_iterations_per_step": one["fluid_iterations"],
        "peak_rss_mb": max(rss) if rss else float("nan"),
        "rss_kb_per_dof": sum(rss) * 1024 / sum(one["dofs"].values()) if rss else float("nan"),
    }


def main():
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    header = f"bench-solvers --iterations, commit {commit}, 2 ranks, load average {load_average()}"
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
    md = markdown_table(["scene", "method", "DOFs", "multipliers", "s/step", "vs monolithic",
                         "outer iterations/solve", "fluid solves/step", "fluid iterations/step",
                         "peak RSS/rank [MB]", "RSS/DOF [KB]"], rows)
    footer = f"load average at the end {load_average()}"
    print("\n" + md + "\n\n" + footer)
    os.makedirs(os.path.join(ROOT, "bench"), exist_ok=True)
    with open(os.path.join(ROOT, "bench", "solver-iterations.md"), "w") as f:
        f.write(f"{header}\n\n{md}\n\n{footer}\n")
    write_csv(os.path.join(ROOT, "bench", "solver-iterations.csv"),
              ["scene", "method", "dofs", "multipliers", "s_per_step", "time_vs_monolithic",
               "outer_iterations_per_solve", "fluid_solves_per_step", "fluid_iterations_per_step",
               "peak_rss_mb_per_rank", "rss_kb_per_dof"], rows)


if __name__ == "__main__":
    main()
