"""What the filled particle costs per step against the paper's ring (issue: fixed-mesh accuracy),
2 ranks: the 10-particle suspension of bench-scaling at 128², 256² and 384² cells (14, 29 and
43 elements per diameter), both schemes one after the other per scene, `REPS` times.

Per scene and scheme: multipliers, GFlop of the last numeric factorisation (MUMPS RINFOG(3)),
matrix patterns over the run, and the median seconds per step over the steps after the first
(from the progress log; the first holds the run's set-up). A step that builds a new pattern is
counted like any other. Writes bench/scheme-cost.{md,csv}."""
import json
import os
import re
import statistics
import subprocess
import sys

sys.path.insert(0, os.path.dirname(__file__))
from common import (BINARY, DEFAULT_SCHEME, ENV, MPIRUN, PAPER_SCHEME, ROOT, git_commit, load_average, suspension,
                    with_scheme, write_bench_table)

WORK = os.path.join(ROOT, "out", "bench-scheme-cost")
STEPS = 9
REPS = 2
CELLS = (128, 256, 384)
SCHEMES = {"paper": PAPER_SCHEME, "default": DEFAULT_SCHEME}
PROGRESS = re.compile(r"step (\d+)/\d+ .*?([0-9.]+) s/step")


def run(text, name):
    """(run.json, seconds of each step after the first) of a STEPS-step run."""
    os.makedirs(WORK, exist_ok=True)
    case, out = os.path.join(WORK, name + ".toml"), os.path.join(WORK, name)
    with open(case, "w") as f:
        f.write(text)
    cmd = MPIRUN + ["-n", "2", BINARY, case, "--output", out, "--force", "--steps", str(STEPS)]
    r = subprocess.run(cmd, env=ENV, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"{name} failed:\n{r.stderr[-3000:]}")
    # The log gives the running mean after each step; its differences are the steps.
    totals = [int(n) * float(t) for n, t in PROGRESS.findall(r.stderr)]
    with open(os.path.join(out, "run.json")) as f:
        return json.load(f), [b - a for a, b in zip(totals, totals[1:])]


def main():
    print(f"bench-scheme-cost, commit {git_commit()}, 2 ranks, load average {load_average()}", flush=True)
    runs, texts = {}, {cells: suspension(10, 0.1, cells) for cells in CELLS}
    for rep in range(REPS):
        for cells in CELLS:
            for scheme, keys in SCHEMES.items():
                info, steps = run(with_scheme(texts[cells], keys), f"{cells}-{scheme}")
                info_steps = runs.setdefault((cells, scheme), [info, []])
                info_steps[0] = info
                info_steps[1].extend(steps)
                print(cells, scheme, rep, [f"{s:.2f}" for s in steps], flush=True)
    rows, csv_rows = [], []
    for cells in CELLS:
        a = float(re.search(r"radius = ([0-9.]+)", texts[cells]).group(1))
        (pi, ps), (di, ds) = runs[(cells, "paper")], runs[(cells, "default")]
        pt, dt = statistics.median(ps), statistics.median(ds)
        n = [cells, round(2 * a * cells), sum(di["dofs"].values()), pi["dofs"]["multipliers"],
             di["dofs"]["multipliers"], pi["factor_flops"] / 1e9, di["factor_flops"] / 1e9,
             pi["patterns"], di["patterns"], pt, dt, dt / pt]
        csv_rows.append([f"{v:.3f}" if isinstance(v, float) else v for v in n])
        rows.append((f"{cells}²", n[1], f"{n[2]:,}", f"{n[3]:,} / {n[4]:,}", f"{n[5]:.0f} / {n[6]:.0f}",
                     f"{n[7]} / {n[8]}", f"{pt:.2f}", f"{dt:.2f}", f"{dt / pt:.2f}"))
    write_bench_table(
        "scheme-cost",
        f"# Filled particle against the paper's ring, 10 particles, {REPS} x {STEPS - 1} steps after the "
        f"first, 2 ranks (commit {git_commit()}; `scripts/bench-scheme-cost`)",
        ["mesh", "elements per diameter", "DOFs (default)", "multipliers paper / default",
         "GFlop per factorisation paper / default", "patterns per run paper / default",
         "paper s/step (median)", "default s/step (median)", "default / paper"],
        ["cells", "per_diameter", "dofs", "multipliers_paper", "multipliers_default", "gflop_paper",
         "gflop_default", "patterns_paper", "patterns_default", "paper_s", "default_s", "ratio"],
        rows, csv_rows)


if __name__ == "__main__":
    main()
