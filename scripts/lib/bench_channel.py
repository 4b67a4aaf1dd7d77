"""What a changing population costs (scripts/bench-scaling --channel): the capture scene of
cases/capture-wire.toml with beads injected until 200 have entered, against closed boxes of
the same mesh and field holding the same number of beads (the channel run's mean): one where
only the wire moves them, and one whose lid slides at the channel's peak speed, so that they
move about as fast as in the channel. Each entry or exit sets the coupled system up again; the
question is whether that shows in the time per step, and in which phase. Writes
bench/channel.{md,csv}."""
import csv
import json
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
from common import BINARY, ENV, MPIRUN, ROOT, load_average, markdown_table, write_csv

WORK = tempfile.mkdtemp(prefix="magsim-channel-")
BASE = open(os.path.join(ROOT, "cases", "capture-wire.toml")).read()
RATE, MEAN, DT, BEADS = 4.0, 1.0, 0.01, 200
# The channel step whose beads fill the closed boxes: about the run's mean count (17.7), and
# a pile on the wire that the boxes' 200 steps integrate stably at this dt.
PROBE = 800


def run(text, name, steps, ranks=2):
    case = os.path.join(WORK, name + ".toml")
    out = os.path.join(WORK, f"{name}-{steps}")
    open(case, "w").write(text)
    cmd = MPIRUN + ["-n", str(ranks), BINARY, case, "--output", out, "--force", "--steps",
                    str(steps)]
    r = subprocess.run(cmd, env=ENV, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"{name} failed:\n{r.stderr[-3000:]}")
    return json.load(open(os.path.join(out, "run.json"))), out


def channel_text():
    t_end = BEADS / RATE
    return (BASE.replace("mean = 0.5", f"mean = {MEAN}").replace("rate = 1.0", f"rate = {RATE}")
            .replace("dt = 0.02", f"dt = {DT}").replace("t_end = 12.0", f"t_end = {t_end}")
            .replace("every = 50", "every = 100000"))


def closed_text(beads, lid=0.0):
    """The same mesh and wire, walls all round (the top one sliding at `lid`), `beads` at the
    channel run's positions."""
    text = channel_text()
    head = text[:text.index("[flow]")]
    tail = text[text.index("[time]"):]
    flow = f"[flow]\ntop = {{ kind = \"moving-wall\", velocity = [{lid}, 0.0] }}\n" if lid else ""
    tables = "".join(f"[[particles]]\ncenter = [{x}, {y}]\nradius = 0.08\nmu_r = 3.0\n"
                     for x, y in beads)
    return head + flow + tables + tail


PHASES = ("population", "stokes_assembly", "stokes_solve")


def per_step(one, full, steps):
    """Seconds per step in all, and in each of PHASES, without the first step."""
    d = lambda k: (full["phases"].get(k, 0.0) - one["phases"].get(k, 0.0)) / (steps - 1)
    return (full["wall_s"] - one["wall_s"]) / (steps - 1), [d(k) for k in PHASES]


def closed_runs(beads, closed_steps):
    """Time per step (and per phase) of the two closed boxes holding `beads`."""
    runs = []
    for lid in (0.0, 1.5 * MEAN):
        c_one, _ = run(closed_text(beads, lid), "closed", 1)
        c_full, _ = run(closed_text(beads, lid), "closed", closed_steps)
        runs.append((c_full, per_step(c_one, c_full, closed_steps)))
    return runs


def mean_of(a, b):
    """The mean of two (s/step, [phase s/step]) timings."""
    return (0.5 * (a[0] + b[0]), [0.5 * (x + y) for x, y in zip(a[1], b[1])])


def main():
    load = load_average()
    steps = int(round(BEADS / RATE / DT))
    closed_steps = 200
    # The closed boxes run before and after the channel (the host's speed drifts over the
    # channel's run), at the beads of a short channel run; their mean is compared.
    last = PROBE
    _, probe_out = run(channel_text(), "channel", last)
    rows = list(csv.DictReader(open(os.path.join(probe_out, "particles.csv"))))
    beads = [(float(r["x"]), float(r["y"])) for r in rows if int(r["step"]) == last]
    before = closed_runs(beads, closed_steps)
    one, _ = run(channel_text(), "channel", 1)
    full, out = run(channel_text(), "channel", steps)
    after = closed_runs(beads, closed_steps)
    rows = list(csv.DictReader(open(os.path.join(out, "particles.csv"))))
    present = [sum(1 for r in rows if int(r["step"]) == s) for s in range(steps + 1)]
    mean_present = sum(present) / len(present)
    scenes = [("channel, beads entering and leaving", steps, f"{mean_present:.1f}",
               f"{full['population']['entered']} / {full['population']['left']} / "
               f"{full['population']['captured']}", full, per_step(one, full, steps))]
    names = (f"closed box, {len(beads)} beads, wire only",
             f"closed box, {len(beads)} beads, lid at {1.5 * MEAN:g}")
    for name, (info, b), (_, a) in zip(names, before, after):
        scenes.append((name, closed_steps, len(beads), "-", info, mean_of(b, a)))
    spread = [f"{b[1][0]:.4f} / {a[1][0]:.4f}" for b, a in zip(before, after)]
    table, csv_rows = [], []
    for name, n, present, events, info, (per, phases) in scenes:
        table.append([name, n, present, events, info["patterns"], f"{per:.4f}"]
                     + [f"{v:.4f}" for v in phases])
        csv_rows.append([name, n, present, info["patterns"], per] + phases)
    write_csv(os.path.join(ROOT, "bench", "channel.csv"),
              ["scene", "steps", "beads_present", "patterns", "s_per_step"]
              + [f"{k}_s_per_step" for k in PHASES], csv_rows)
    per, c_per, l_per = (scenes[0][5][0], scenes[1][5][0], scenes[2][5][0])
    report = [
        "# A changing population against a closed box",
        "",
        f"`scripts/bench-scaling --channel`; 2 ranks, load average at start {load}.",
        "",
        f"`cases/capture-wire.toml` at mean speed {MEAN}, {RATE:g} beads per unit time until "
        f"{BEADS} have entered, dt = {DT}; the closed boxes have the same mesh and wire and the "
        f"beads of the channel's step {last}, and run before and after it: their time per step "
        f"is the mean of the two runs (wire only {spread[0]} s, lid {spread[1]} s). Time per "
        f"step excludes the first step.",
        "",
        markdown_table(["scene", "steps", "beads present (mean)", "entered / left / captured",
                        "matrix patterns", "s per step"] + [f"{k} [s/step]" for k in PHASES],
                       table),
        "",
        f"Ratio channel / closed: {per / c_per:.2f} (wire only), {per / l_per:.2f} (sliding lid).",
    ]
    with open(os.path.join(ROOT, "bench", "channel.md"), "w") as f:
        f.write("\n".join(report) + "\n")
    print("\n".join(report))
    subprocess.run(["rm", "-rf", WORK], check=True)


if __name__ == "__main__":
    main()
