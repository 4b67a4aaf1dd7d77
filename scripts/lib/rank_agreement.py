"""Rank agreement of the chain cases: run a chain case on 1 and 2 ranks for N steps and print the
largest difference of the particle positions between the two at a few steps (README, "Rank
agreement"). The magnetic solve runs to rtol 1e-15 as in tests/applications.rs, so what remains
is the partition's round-off and what the scene's dynamics make of it.
Usage: rank_agreement.py [--coarse] [--steps N] [MA ...]"""
import argparse
import csv
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
from chains import coarse_chain_text  # noqa: E402
from common import ROOT, load_average, markdown_table, run_case, write_csv  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--coarse", action="store_true", help="n = 80 (the tests' coarse twin) instead of 136")
ap.add_argument("--steps", type=int, default=100)
ap.add_argument("mason", nargs="*", default=["0.1", "0.002"])
args = ap.parse_args()


def positions(out):
    """{step: {id: (x, y)}} from particles.csv."""
    steps = {}
    with open(os.path.join(out, "particles.csv")) as f:
        for r in csv.DictReader(f):
            steps.setdefault(int(r["step"]), {})[int(r["id"])] = (float(r["x"]), float(r["y"]))
    return steps


out_root = os.path.join(ROOT, "verify", "ranks")
os.makedirs(out_root, exist_ok=True)
marks = sorted({s for s in (20, 50, args.steps) if s <= args.steps})
mesh = "n = 80" if args.coarse else "n = 136"
print(f"load average {load_average()}")
rows = []
for ma in args.mason:
    text = open(os.path.join(ROOT, "cases", f"chain-ma{ma}.toml")).read()
    if args.coarse:
        text = coarse_chain_text(text)
    runs = {}
    for ranks in (1, 2):
        _, out = run_case(text, ranks=ranks, petsc=("-magnetic_ksp_rtol", "1e-15"), workdir=out_root,
                          name=f"ma{ma}-{'coarse' if args.coarse else 'n136'}-np{ranks}",
                          flags=("--steps", str(args.steps)))
        runs[ranks] = positions(out)
    diff = [max(abs(a - b) for i, p in runs[1][k].items() for a, b in zip(p, runs[2][k][i])) for k in marks]
    rows.append((f"Ma = {ma}", mesh, *[f"{d:.1e}" for d in diff]))
    print(rows[-1], flush=True)
header = ["chain", "mesh", *[f"step {k}" for k in marks]]
table = markdown_table(header, rows)
print(table)
tag = "coarse" if args.coarse else "n136"
write_csv(os.path.join(out_root, f"ranks-{tag}.csv"), header, rows)
