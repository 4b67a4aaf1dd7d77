"""Capture efficiency against the flow speed (scripts/capture-sweep): the scene of
cases/capture-wire.toml, with eight beads injected at the same heights (same seed) at every
speed, spaced by the same distance in flow-through units, and the run long enough for each
bead to be captured or to leave. Efficiency = captured / injected. The first 800 steps of the
slowest run are also cut half-way and continued with --restart, on 1 rank, where every solve
is deterministic: its events and particle rows must be those of the uninterrupted run, bit
for bit. Writes bench/capture/{results.md,efficiency.csv,efficiency.png}."""
import csv
import os
import re
import subprocess
import sys

sys.path.insert(0, os.path.dirname(__file__))
from common import (BINARY, ENV, MPIRUN, ROOT, ensure_python_packages, load_average,
                    markdown_table, run_case, write_csv)

ensure_python_packages("matplotlib")
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

OUT = os.path.join(ROOT, "bench", "capture")
BASE = open(os.path.join(ROOT, "cases", "capture-wire.toml")).read()
SPEEDS = [0.25, 0.5, 1.0, 2.0, 4.0]
BEADS = 8
LENGTH = 4.0


def case(mean):
    """The capture scene at mean speed `mean`: beads every 0.6 flow-through lengths' worth
    of time, a step that keeps the fastest bead under a quarter radius per step."""
    spacing = 0.6 / mean
    times = ", ".join(f"{k * spacing:.6g}" for k in range(BEADS))
    dt = min(0.02, 0.01 / mean)
    t_end = (BEADS - 1) * spacing + 2.0 * LENGTH / mean
    steps = int(round(t_end / dt))
    text = (BASE.replace("mean = 0.5", f"mean = {mean}")
            .replace("rate = 1.0", f"times = [{times}]")
            .replace("dt = 0.02", f"dt = {dt}")
            .replace("t_end = 12.0", f"t_end = {steps * dt}")
            .replace("every = 50", f"every = {steps}\ncheckpoint_every = {steps // 4}"))
    return text, steps


def events(out):
    with open(os.path.join(out, "events.csv")) as f:
        return list(csv.reader(f))[1:]


def restart_check(text, steps, workdir):
    """Run `steps` steps on 1 rank; again, cut after `steps // 2` and continued with
    --restart from the checkpoint before the cut; (same events, same rows, event count)."""
    text = re.sub(r"checkpoint_every = \d+", "checkpoint_every = 100", text)
    _, full = run_case(text, ranks=1, workdir=workdir, name="full", flags=["--steps", str(steps)])
    case_path = os.path.join(workdir, "full.toml")
    cut = os.path.join(workdir, "cut")
    base = MPIRUN + ["-n", "1", BINARY, case_path, "--output", cut]
    subprocess.run(base + ["--force", "--steps", str(steps // 2)], env=ENV, check=True,
                   capture_output=True)
    subprocess.run(base + ["--restart", "--steps", str(steps)], env=ENV, check=True,
                   capture_output=True)
    read = [open(os.path.join(d, "particles.csv")).read() for d in (full, cut)]
    return events(full) == events(cut), read[0] == read[1], len(events(full))


def plot(csv_rows):
    """efficiency.png from the rows of efficiency.csv."""
    speeds = [float(r[0]) for r in csv_rows]
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(speeds, [float(r[6]) for r in csv_rows], "o-")
    ax.set_xscale("log")
    ax.set_xticks(speeds, [f"{s:g}" for s in speeds])
    ax.minorticks_off()
    ax.set_xlabel("mean flow speed")
    ax.set_ylabel("captured / injected")
    ax.set_ylim(-0.05, 1.05)
    ax.set_title(f"cases/capture-wire.toml, {BEADS} beads per speed")
    fig.tight_layout()
    fig.savefig(os.path.join(OUT, "efficiency.png"), dpi=120)


def main():
    os.makedirs(OUT, exist_ok=True)
    load = load_average()
    table, csv_rows = [], []
    for mean in SPEEDS:
        text, steps = case(mean)
        info, out = run_case(text, name=f"capture-{mean}")
        pop = info["population"]
        unresolved = pop["entered"] - pop["captured"] - pop["left"]
        eff = pop["captured"] / pop["entered"]
        table.append([mean, steps, pop["entered"], pop["captured"], pop["left"], unresolved,
                      f"{eff:.3f}", f"{info['wall_s']:.1f}"])
        csv_rows.append([mean, steps, pop["entered"], pop["captured"], pop["left"],
                         unresolved, eff, info["wall_s"]])
    write_csv(os.path.join(OUT, "efficiency.csv"),
              ["mean_speed", "steps", "injected", "captured", "left", "unresolved",
               "efficiency", "wall_s"], csv_rows)
    text, steps = case(SPEEDS[0])
    steps = min(steps, 800)
    same_events, same_rows, n_events = restart_check(text, steps, os.path.join(OUT, "tmp"))
    subprocess.run(["rm", "-rf", os.path.join(OUT, "tmp")], check=True)
    plot(csv_rows)
    monotone = all(a[6] >= b[6] for a, b in zip(csv_rows, csv_rows[1:]))
    report = [
        "# Capture efficiency against the flow speed",
        "",
        f"`scripts/capture-sweep`; 2 ranks, load average at start {load}.",
        "",
        "The scene of `cases/capture-wire.toml`; eight beads at the same heights at every speed.",
        "",
        markdown_table(["mean speed", "steps", "injected", "captured", "left", "unresolved",
                        "efficiency", "wall [s]"], table),
        "",
        f"Efficiency falls monotonically with the speed: {'yes' if monotone else 'NO'}.",
        "",
        f"Restart check (the slowest run's first {steps} steps on 1 rank, cut after {steps // 2} "
        f"and continued with `--restart`): events identical: {'yes' if same_events else 'NO'} "
        f"({n_events} events); `particles.csv` identical: {'yes' if same_rows else 'NO'}. On 2 "
        "ranks MUMPS's parallel factorisation is not bitwise reproducible and the beads' "
        "contacts amplify round-off over hundreds of steps, so only 1 rank can be compared "
        "exactly.",
        "",
        "![capture efficiency](efficiency.png)",
    ]
    with open(os.path.join(OUT, "results.md"), "w") as f:
        f.write("\n".join(report) + "\n")
    print("\n".join(report))
    if not (monotone and same_events and same_rows):
        sys.exit("capture-sweep: a check failed (see above)")


if __name__ == "__main__":
    if sys.argv[1:] == ["--plot-only"]:  # redraw from bench/capture/efficiency.csv
        with open(os.path.join(OUT, "efficiency.csv")) as f:
            plot(list(csv.reader(f))[1:])
    else:
        main()
