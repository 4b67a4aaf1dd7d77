"""Table of scripts/bench-peer: medians per (tool, problem, ranks), ratios magsim / DOLFINx."""
import csv
import json
import statistics
import sys

rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
load, commit = sys.argv[2], sys.argv[3]
STEP_PHASES = ["magnetic_assembly", "magnetic_solve", "stokes_assembly", "stokes_solve", "particles", "output"]


def times(r):
    """(assembly, solve, dofs) of one row; a magsim chain row gives the totals over its solves
    (the run's steps plus the initial solve: see `solves()`)."""
    d = r["r"]
    if r["tool"] == "dolfinx":
        return d["assembly_s"], d["solve_s"], d["dofs"]
    ph = d["phases"]
    if r["problem"] == "poisson":
        return ph["magnetic_assembly"], ph["magnetic_solve"], d["dofs"]["magnetic"]
    asm = ph["magnetic_assembly"] + ph["stokes_assembly"]
    rest = sum(ph.get(k, 0.0) for k in STEP_PHASES) - asm
    return asm, rest, d["dofs"]["magnetic"] + d["dofs"]["stokes"] + d["dofs"]["multipliers"]


def solves(problem):
    """Coupled solves of a magsim chain run of `chainN`: N steps plus the initial one."""
    return int(problem[len("chain"):]) + 1


groups = {}
for r in rows:
    groups.setdefault((r["tool"], r["problem"], r["n"], r["ranks"]), []).append(times(r))
med = {k: tuple(statistics.median(x[i] for x in v) for i in range(2)) + (v[0][2],) for k, v in groups.items()}
out = csv.writer(open("bench/peer.csv", "w"))
out.writerow(["comparison", "ranks", "magsim_dofs", "magsim_assembly_s", "magsim_solve_s", "peer_dofs", "peer_assembly_s", "peer_solve_s", "ratio"])
print(f"\nmagsim vs DOLFINx 0.5.2 (same PETSc 3.18), median of {len(rows) // len(groups)} runs, commit {commit}, load average {load}\n")
print("| comparison | ranks | magsim DOFs | magsim asm + solve [s] | DOLFINx DOFs | DOLFINx asm + solve [s] | ratio magsim/DOLFINx |")
print("|---|---|---|---|---|---|---|")
for ranks in (1, 2):
    m = med[("magsim", "poisson", 256, ranks)]
    p = med[("dolfinx", "poisson", 256, ranks)]
    ratio = (m[0] + m[1]) / (p[0] + p[1])
    print(f"| Q2 Poisson N = 256, CG rtol 1e-10 (magsim two-level, DOLFINx BoomerAMG) | {ranks} | {m[2]:,} | {m[0]:.3f} + {m[1]:.3f} | {p[2]:,} | {p[0]:.3f} + {p[1]:.3f} | {ratio:.2f} |")
    out.writerow(["poisson-256", ranks, m[2], m[0], m[1], p[2], p[0], p[1], ratio])
    pp = med[("dolfinx", "poisson", 128, ranks)]
    ps = med[("dolfinx", "stokes", 128, ranks)]
    peer = pp[0] + pp[1] + ps[0] + ps[1]
    short, long = med[("magsim", "chain4", 136, ranks)], med[("magsim", "chain12", 136, ranks)]
    n4, n12 = solves("chain4"), solves("chain12")
    steps = [
        ("one coupled chain step (mean of a 4-step run) vs Poisson + Stokes (MUMPS) N = 128",
         "chain-step-4-vs-poisson+stokes-128", (short[0] / n4, short[1] / n4)),
        ("one coupled chain step (of a long run: 12 steps minus 4) vs Poisson + Stokes (MUMPS) N = 128",
         "chain-step-long-vs-poisson+stokes-128",
         ((long[0] - short[0]) / (n12 - n4), (long[1] - short[1]) / (n12 - n4))),
    ]
    for label, key, c in steps:
        ratio = (c[0] + c[1]) / peer
        print(f"| {label} | {ranks} | {short[2]:,} | {c[0]:.3f} + {c[1]:.3f} | {pp[2] + ps[2]:,} | {pp[0] + ps[0]:.3f} + {pp[1] + ps[1]:.3f} | {ratio:.2f} |")
        out.writerow([key, ranks, short[2], c[0], c[1], pp[2] + ps[2], pp[0] + ps[0], pp[1] + ps[1], ratio])
