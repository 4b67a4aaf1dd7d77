"""Scaling of the time step (issue: performance), all on this machine in one run:

(a) strong scaling: one step of the chain case and of the 200-particle suspension (> 1M DOFs)
    on 1 and 2 ranks, plus 4 ranks oversubscribed (correctness only: the velocities must agree);
(b) size scaling: time per step against DOFs at 10 particles, and against the particle count
    (10, 100, 1000 at area fraction 0.1) on a fixed mesh; log–log slopes printed;
(c) peak resident memory per rank (RSS) and per DOF.

Time per step = (wall(1 + S steps) - wall(1 step)) / S, so set-up, the first solve and the
fixed pivot order's one nested dissection are excluded. Writes
bench/scaling.csv, bench/scaling.png and prints Markdown tables."""
import math
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
from common import (ROOT, ensure_python_packages, git_commit, load_average, markdown_table,
                    run_with_rss, suspension, write_csv)

ensure_python_packages("matplotlib")
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

WORK = tempfile.mkdtemp(prefix="magsim-scaling-")
STEPS = 2
# The chain's steps differ by which of them build a new pattern or lag (0.35-0.65 s on
# 2 ranks): its two-step samples scattered by 2x, so it is timed over 10 (0.6 s each).
CHAIN_STEPS = 10


def per_step(text, ranks, name, steps=STEPS):
    """(seconds per step, DOFs, peak RSS per rank [MB], velocities after step 1)."""
    # A run of 0 steps is a single solve (PETSc's own MUMPS ordering); a time-stepping run pays
    # the fixed pivot order's nested dissection once, at its first solve. So both runs step:
    # 1 + steps steps minus 1 step leaves `steps` steps without any one-time cost.
    one, _ = run_with_rss(text, ranks, 1, name, WORK)
    some, rss = run_with_rss(text, ranks, 1 + steps, name, WORK)
    dofs = sum(one["dofs"].get(k, 0) for k in ("magnetic", "stokes", "multipliers"))
    return (some["wall_s"] - one["wall_s"]) / steps, dofs, rss, [p["velocity"] for p in one["particles"]]


def slope(xs, ys):
    lx, ly = [math.log(x) for x in xs], [math.log(y) for y in ys]
    mx, my = sum(lx) / len(lx), sum(ly) / len(ly)
    return sum((a - mx) * (b - my) for a, b in zip(lx, ly)) / sum((a - mx) ** 2 for a in lx)


def strong(rows):
    chain = open(os.path.join(ROOT, "cases", "chain-ma0.002.toml")).read()
    susp = open(os.path.join(ROOT, "cases", "suspension-200.toml")).read()
    table = []
    for name, text, steps in (("chain", chain, CHAIN_STEPS), ("suspension-200", susp, STEPS)):
        base = None
        for ranks in (1, 2, 4):
            t, dofs, rss, vel = per_step(text, ranks, name, steps)
            base = base or (t, vel)
            # Relative to the largest particle speed: components that vanish by symmetry
            # (1e-11 of round-off) would make a component-wise ratio meaningless.
            scale = max(abs(a) for va in base[1] for a in va[:2])
            diff = max(abs(a - b) for va, vb in zip(base[1], vel) for a, b in zip(va[:2], vb[:2])) / scale
            eff = base[0] / (ranks * t) if ranks <= 2 else float("nan")
            table.append((name, ranks, f"{dofs:,}", f"{t:.3f}", "—" if ranks > 2 else f"{eff:.2f}",
                          f"{max(rss):.0f}", f"{sum(rss) * 1e6 / dofs / 1024:.1f}", f"{diff:.1e}"))
            rows.append(("strong", name, ranks, dofs, t, max(rss), diff))
            print(table[-1], flush=True)
    print("\n(a) Strong scaling, time per step (4 ranks oversubscribed on 2 cores: correctness only)\n")
    print(markdown_table(["case", "ranks", "DOFs", "s/step", "efficiency", "peak RSS/rank [MB]",
                          "KB per DOF (all ranks)", "max |U - U(1 rank)| / max |U|"], table))


def size_study(rows, ranks):
    """Time per step against DOFs and against particle count on `ranks` ranks; the slopes."""
    pts, counts = [], []
    for cells in (64, 128, 256, 384):
        t, dofs, rss, _ = per_step(suspension(10, 0.1, cells), ranks, f"size{cells}")
        pts.append((cells, dofs, t, max(rss)))
        rows.append(("dofs", cells, ranks, dofs, t, max(rss), 0.0))
        print(pts[-1], flush=True)
    for n in (10, 100, 1000):
        t, dofs, rss, _ = per_step(suspension(n, 0.1, 360), ranks, f"count{n}")
        counts.append((n, dofs, t, max(rss)))
        rows.append(("particles", n, ranks, dofs, t, max(rss), 0.0))
        print(counts[-1], flush=True)
    s1 = slope([p[1] for p in pts], [p[2] for p in pts])
    s2 = slope([c[0] for c in counts], [c[2] for c in counts])
    print(f"\n(b) Time per step on {ranks} rank(s) against DOFs (10 particles) and particle count "
          "(360² cells)\n")
    print(markdown_table(["mesh", "DOFs", "s/step", "peak RSS/rank [MB]"],
                         [(f"{c}²", f"{d:,}", f"{t:.3f}", f"{r:.0f}") for c, d, t, r in pts]))
    print(f"\nlog–log slope against DOFs: {s1:.2f}\n")
    print(markdown_table(["particles", "DOFs", "s/step", "peak RSS/rank [MB]"],
                         [(n, f"{d:,}", f"{t:.3f}", f"{r:.0f}") for n, d, t, r in counts]))
    print(f"\nlog–log slope against particle count: {s2:.2f}")
    return pts, counts, s1, s2


def size(rows, rank_counts, png):
    """The size study on each of `rank_counts`, drawn into `png`."""
    fig, ax = plt.subplots(1, 2, figsize=(9, 4))
    for ranks in rank_counts:
        pts, counts, s1, s2 = size_study(rows, ranks)
        ax[0].loglog([p[1] for p in pts], [p[2] for p in pts], "o-",
                     label=f"{ranks} rank(s), slope {s1:.2f}")
        ax[1].loglog([c[0] for c in counts], [c[2] for c in counts], "s-",
                     label=f"{ranks} rank(s), slope {s2:.2f}")
    ax[0].set(xlabel="DOFs", ylabel="s per step", title="10 particles")
    ax[1].set(xlabel="particles", ylabel="s per step", title="360² cells")
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
        a.legend()
    fig.tight_layout()
    fig.savefig(png, dpi=120)


def main():
    """`--size-only RANKS` (e.g. `1` or `1,2`): only the size study, on those rank counts,
    into bench/scaling-size-r<RANKS>.{csv,png}; otherwise the whole bench on 2 ranks."""
    os.makedirs(os.path.join(ROOT, "bench"), exist_ok=True)
    commit = git_commit()
    print(f"bench-scaling, commit {commit}, load average {load_average()}")
    rows = []
    if len(sys.argv) == 3 and sys.argv[1] == "--size-only":
        counts = [int(r) for r in sys.argv[2].split(",")]
        stem = os.path.join(ROOT, "bench", "scaling-size-r" + "-".join(map(str, counts)))
    elif len(sys.argv) == 1:
        counts, stem = [2], os.path.join(ROOT, "bench", "scaling")
        strong(rows)
    else:
        sys.exit("usage: scripts/bench-scaling [--size-only RANKS]  (RANKS: 1 or 1,2)")
    size(rows, counts, stem + ".png")
    write_csv(stem + ".csv",
              ["study", "case", "ranks", "dofs", "s_per_step", "peak_rss_mb", "rel_diff_vs_1_rank"], rows)
    print(f"\nload average at the end {load_average()}")


if __name__ == "__main__":
    main()
