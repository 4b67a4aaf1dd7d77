"""Figures of §5: trajectories of both particles for every initial angle (Fig. 11), X(t*), Y(t*)
of the first particle for the Mason numbers (Fig. 13), and snapshots of the Ma = 0.002 chain
with streamlines and the field direction (Fig. 14). Reads out/<case>/ when present, otherwise
runs the case (two-particle cases on their coarse twins unless --fine). PNG + CSV in figures/."""
import argparse
import csv
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
from chains import read_chains, read_tracks  # noqa: E402
from common import ROOT, ensure_python_packages, run_case, write_csv  # noqa: E402

ensure_python_packages("h5py", "matplotlib", "scipy")
import h5py  # noqa: E402
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.interpolate import griddata  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--fine", action="store_true", help="use the paper's meshes for the pairs")
args = ap.parse_args()
FIG = os.path.join(ROOT, "figures")
os.makedirs(FIG, exist_ok=True)


def output_of(case):
    """Output directory of a shipped case, running it if it has not been run."""
    out = os.path.join(ROOT, "out", case)
    if not os.path.exists(os.path.join(out, "particles.csv")):
        text = open(os.path.join(ROOT, "cases", case + ".toml")).read()
        _, out = run_case(text, ranks=2, workdir=os.path.join(ROOT, "out"), name=case)
    return out


def fig11():
    plt.figure(figsize=(5, 5))
    t = np.linspace(0, 2 * math.pi, 200)
    # Initial positions lie on the circle of radius 2a about the centre (distance 4a apart).
    plt.plot(0.5 + 0.05 * np.cos(t), 0.5 + 0.05 * np.sin(t), "k-", lw=0.8)
    rows = []
    for k, theta in enumerate((0, 20, 45, 80, 90)):
        case = f"two-particles-theta{theta}" + ("" if args.fine else "-coarse")
        tracks = read_tracks(output_of(case))
        for pid, tr in tracks.items():
            xs, ys = [p[1] for p in tr], [p[2] for p in tr]
            plt.plot(xs, ys, "-", label=f"θ = {theta}°" if pid == 0 else None, color=f"C{k}")
            rows += [(theta, pid, *p) for p in tr]
    write_csv(os.path.join(FIG, "fig11_trajectories.csv"), ["theta0", "id", "t", "x", "y"], rows)
    plt.xlim(0.3, 0.7)
    plt.ylim(0.3, 0.7)
    plt.gca().set_aspect("equal")
    plt.xlabel("x")
    plt.ylabel("y")
    plt.legend(fontsize=8)
    plt.title("Fig. 11: two particles in a uniform horizontal field")
    plt.tight_layout()
    plt.savefig(os.path.join(FIG, "fig11_trajectories.png"), dpi=120)


def fig13_tracks():
    """{Ma: (build head, [(t, x, y)])} of P1 for the four Mason numbers of Fig. 13: from the runs
    in out/chain-ma<Ma>/, else from the CSV an earlier call wrote, so that the figure can be
    redrawn after rerunning only some of the cases. The build head is run.json's `versions.git`:
    the commit the binary was built at (uncommitted changes in that build do not show)."""
    masons = ("0.0005", "0.002", "0.005", "0.01")
    old = {}
    csv_path = os.path.join(FIG, "fig13_first_particle.csv")
    if os.path.exists(csv_path):
        with open(csv_path) as f:
            for r in csv.DictReader(f):
                _, rows = old.setdefault(r["mason"], [r.get("build_head", "unknown"), []])
                rows.append((float(r["t"]), float(r["x"]), float(r["y"])))
    tracks = {}
    for ma in masons:
        out = os.path.join(ROOT, "out", f"chain-ma{ma}")
        if os.path.exists(os.path.join(out, "particles.csv")):
            with open(os.path.join(out, "run.json")) as f:
                commit = json.load(f).get("versions", {}).get("git", "unknown")
            tracks[ma] = (commit, read_tracks(out)[0])
        elif ma in old:
            tracks[ma] = tuple(old[ma])
    return tracks


def fig13():
    tracks = fig13_tracks()
    if not tracks:
        print("fig13: no chain runs in out/ (run scripts/run cases/chain-maX.toml first); skipped")
        return
    fig, axes = plt.subplots(len(tracks), 1, figsize=(6, 2.2 * len(tracks)), squeeze=False)
    rows = []
    for ax, (ma, (commit, tr)) in zip(axes[:, 0], tracks.items()):
        ax.plot([p[0] for p in tr], [p[1] for p in tr], label="X")
        ax.plot([p[0] for p in tr], [p[2] for p in tr], label="Y")
        ax.set_ylabel(f"Ma = {ma}")
        rows += [(ma, *p, commit) for p in tr]
    axes[-1, 0].set_xlabel("t*")
    axes[0, 0].legend(fontsize=8)
    write_csv(os.path.join(FIG, "fig13_first_particle.csv"), ["mason", "t", "x", "y", "build_head"], rows)
    plt.tight_layout()
    plt.savefig(os.path.join(FIG, "fig13_first_particle.png"), dpi=120)


def events(out):
    """(break-up, reformation) times t* and whether the chain re-formed: the first step with two
    or more chains, and the first later step with one chain again (else the first later drop of
    the count); the paper's Fig. 14 shows these two moments."""
    chains = read_chains(out)
    split = next((i for i, (_, _, c) in enumerate(chains) if c >= 2), None)
    if split is None:
        return [2.4, 8.6], False
    later = range(split + 1, len(chains))
    merge = next((i for i in later if chains[i][2] == 1), None)
    reformed = merge is not None
    if merge is None:
        merge = next((i for i in later if chains[i][2] < chains[i - 1][2]), len(chains) - 1)
    return [chains[split][0], chains[merge][0]], reformed


def fig14(ma="0.002"):
    """Fig. 14 from out/chain-ma{ma}: the shipped Ma = 0.002 case (fig14_*.png/csv), or another
    Mason number such as the held-gap-corrected 0.00138 (fig14_*_ma{ma}.png/csv)."""
    out = os.path.join(ROOT, "out", f"chain-ma{ma}")
    suffix = "" if ma == "0.002" else f"_ma{ma}"
    if not os.path.exists(os.path.join(out, "fields.h5")):
        print(f"fig14: no Ma = {ma} chain run in out/; skipped")
        return
    with h5py.File(os.path.join(out, "fields.h5")) as f:
        nodes = f["mesh/nodes"][:]
        steps = sorted(f["steps"], key=int)
        table = f["particles"][:]
        moments, reformed = events(out)
        wanted = [t + d for t in moments for d in (-0.2, 0.0, 0.2)]
        times = {s: f[f"steps/{s}"].attrs["time"] for s in steps}
        picks = [min(steps, key=lambda s: abs(times[s] - w)) for w in wanted]
        fig, axes = plt.subplots(2, 3, figsize=(10, 6.8))
        gx, gy = np.meshgrid(np.linspace(0, 1, 120), np.linspace(0, 1, 120))
        for ax, s in zip(axes.flat, picks):
            u = f[f"steps/{s}/u"][:]
            ux = griddata(nodes, u[:, 0], (gx, gy))
            uy = griddata(nodes, u[:, 1], (gx, gy))
            ax.streamplot(gx, gy, ux, uy, density=1.2, linewidth=0.5, color="0.5")
            rows = table[table[:, 0] == int(s)]
            for r in rows:
                ax.add_patch(plt.Circle((r[3], r[4]), 0.025, color="k"))
            t = times[s]
            ax.arrow(0.5, 0.5, 0.3 * math.cos(t), 0.3 * math.sin(t), width=0.006, color="C3")
            ax.set_title(f"t* = {t:.1f}")
            ax.set_xlim(0, 1)
            ax.set_ylim(0, 1)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
    bottom = "reformation into one chain" if reformed else "pieces joining (it never re-forms one chain)"
    plt.suptitle(f"Fig. 14: Ma = {ma}, break-up (top) and {bottom} (bottom)")
    plt.tight_layout()
    plt.savefig(os.path.join(FIG, f"fig14_chain_snapshots{suffix}.png"), dpi=110)
    shown = table[np.isin(table[:, 0], [int(s) for s in picks])]  # the snapshots' rows only
    write_csv(os.path.join(FIG, f"fig14_particles{suffix}.csv"), ["step", "t", "id", "x", "y", "theta", "u", "v",
                                                         "omega", "fx", "fy", "torque"], shown.tolist())


def magsim_plots():
    """`magsim-mpi plot` on every run in out/ used above: trajectories, particles, |B|, speed."""
    import subprocess
    from common import BINARY
    for run in sorted(os.listdir(os.path.join(ROOT, "out"))):
        out = os.path.join(ROOT, "out", run)
        if os.path.exists(os.path.join(out, "run.json")):
            dest = os.path.join(FIG, "runs", run)
            subprocess.run([BINARY, "plot", out, "--output", dest], check=True, capture_output=True)
            print(f"magsim-mpi plot {out} -> {dest}")


if __name__ == "__main__":
    fig11()
    fig13()
    fig14()
    fig14("0.00138")
    magsim_plots()
    print(f"figures in {FIG}")
