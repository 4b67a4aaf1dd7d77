"""The two coupled-solve strategies side by side in one run (issue: the solver), 2 ranks:
monolithic (a lagged MUMPS LDLT of the whole coupled system) against ring-schur (the fluid
operator factorised once, CG on the constraint space of multipliers and hard-contact forces).

Per scene: seconds per step ((wall of 1 + S steps) - (wall of 1 step)) / S, so the one-time
set-up, including ring-schur's fluid factorisation, is excluded; coupled solves per step (the
hard-contact loop re-solves), outer Krylov iterations per solve, fluid solves per step, and the
largest velocity difference between the two after 1 + S steps. Writes bench/solvers.{md,csv}."""
import os
import re
import sys

sys.path.insert(0, os.path.dirname(__file__))
from common import ROOT, git_commit, load_average, run_case, suspension, write_bench_table

WORK = os.path.join(ROOT, "out", "bench-solvers")


def scenes():
    case = lambda name: open(os.path.join(ROOT, "cases", name)).read()
    return [
        ("chain-ma0.002 (17 touching, hard contacts)", case("chain-ma0.002.toml"), 10),
        ("10 particles, 256²", suspension(10, 0.1, 256), 2),
        ("suspension-200", case("suspension-200.toml"), 2),
    ]


def measure(name, text, method, steps):
    text = text.rstrip() + f'\n[solver]\nstokes_method = "{method}"\n'
    tag = re.sub(r"\W+", "-", name)[:20] + "-" + method
    one, _ = run_case(text, workdir=WORK, name=tag + "-1", flags=["--steps", "1"])
    some, _ = run_case(text, workdir=WORK, name=tag + "-n", flags=["--steps", str(1 + steps)])
    per = lambda key: (some[key] - one[key]) / steps
    solves = some["stokes_solves"] - one["stokes_solves"]
    its = (some["stokes_iterations"] - one["stokes_iterations"]) / max(solves, 1)
    return {
        "s_per_step": per("wall_s"),
        "solves_per_step": per("stokes_solves"),
        "iterations_per_solve": its,
        "fluid_solves_per_step": per("fluid_solves"),
        "dofs": sum(one["dofs"].get(k, 0) for k in ("magnetic", "stokes", "multipliers")),
        "velocity": [p["velocity"] for p in some["particles"]],
    }


def main():
    header = f"bench-solvers, commit {git_commit()}, load average {load_average()}"
    print(header, flush=True)
    rows = []
    for name, text, steps in scenes():
        m = {method: measure(name, text, method, steps) for method in ("monolithic", "ring-schur")}
        vm, vr = m["monolithic"]["velocity"], m["ring-schur"]["velocity"]
        scale = max(abs(a) for v in vm for a in v[:2])
        diff = max(abs(a - b) for x, y in zip(vm, vr) for a, b in zip(x[:2], y[:2])) / scale
        ratio = m["ring-schur"]["s_per_step"] / m["monolithic"]["s_per_step"]
        for method, r in m.items():
            row = (name, method, f"{r['dofs']:,}", f"{r['s_per_step']:.3f}", f"{r['solves_per_step']:.2f}",
                   f"{r['iterations_per_solve']:.1f}", f"{r['fluid_solves_per_step']:.1f}",
                   f"{ratio:.2f}" if method == "ring-schur" else "1", f"{diff:.1e}")
            rows.append(row)
            print(row, flush=True)
    write_bench_table("solvers", header,
                      ["scene", "method", "DOFs", "s/step", "solves/step", "outer iterations/solve",
                       "fluid solves/step", "time vs monolithic", "max |ΔU|/max|U|"],
                      ["scene", "method", "dofs", "s_per_step", "solves_per_step", "iterations_per_solve",
                       "fluid_solves_per_step", "time_vs_monolithic", "max_rel_velocity_difference"], rows)


if __name__ == "__main__":
    main()
