"""What a changing population costs (scripts/bench-scaling --channel): the capture scene of
cases/capture-wire.toml with beads injected until 200 have entered, against a closed box of
the same mesh and field holding the same number of beads (the channel run's mean), moved for
the same kind of steps. Each entry or exit sets the coupled system up again; the question is
whether that shows in the time per step. Writes bench/channel.{md,csv}."""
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


def closed_text(beads):
    """The same mesh and wire, walls all round, `beads` at the channel run's positions."""
    text = channel_text()
    head = text[:text.index("[flow]")]
    tail = text[text.index("[time]"):]
    tables = "".join(f"[[particles]]\ncenter = [{x}, {y}]\nradius = 0.08\nmu_r = 3.0\n"
                     for x, y in beads)
    return head + tables + tail


def main():
    load = load_average()
    steps = int(round(BEADS / RATE / DT))
    one, _ = run(channel_text(), "channel", 1)
    full, out = run(channel_text(), "channel", steps)
    rows = list(csv.DictReader(open(os.path.join(out, "particles.csv"))))
    present = [sum(1 for r in rows if int(r["step"]) == s) for s in range(steps + 1)]
    mean_present = sum(present) / len(present)
    # The closed box: the beads of the step whose count is nearest the mean.
    step = min(range(steps + 1), key=lambda s: abs(present[s] - mean_present))
    beads = [(float(r["x"]), float(r["y"])) for r in rows if int(r["step"]) == step]
    closed_steps = 200
    c_one, _ = run(closed_text(beads), "closed", 1)
    c_full, _ = run(closed_text(beads), "closed", closed_steps)
    per = (full["wall_s"] - one["wall_s"]) / (steps - 1)
    c_per = (c_full["wall_s"] - c_one["wall_s"]) / (closed_steps - 1)
    pop = full["population"]
    table = [
        ["channel, beads entering and leaving", steps, f"{mean_present:.1f}",
         f"{pop['entered']} / {pop['left']} / {pop['captured']}", full["patterns"],
         f"{per:.4f}"],
        [f"closed box, {len(beads)} beads", closed_steps, len(beads), "-", c_full["patterns"],
         f"{c_per:.4f}"],
    ]
    write_csv(os.path.join(ROOT, "bench", "channel.csv"),
              ["scene", "steps", "beads_present", "entered", "left", "captured", "patterns",
               "s_per_step"],
              [["channel", steps, mean_present, pop["entered"], pop["left"], pop["captured"],
                full["patterns"], per],
               ["closed", closed_steps, len(beads), 0, 0, 0, c_full["patterns"], c_per]])
    report = [
        "# A changing population against a closed box",
        "",
        f"`scripts/bench-scaling --channel`; 2 ranks, load average at start {load}.",
        "",
        f"`cases/capture-wire.toml` at mean speed {MEAN}, {RATE:g} beads per unit time until "
        f"{BEADS} have entered, dt = {DT}; the closed box has the same mesh, wire and bead count "
        f"(step {step} of the channel run). Time per step excludes the first step.",
        "",
        markdown_table(["scene", "steps", "beads present (mean)", "entered / left / captured",
                        "matrix patterns", "s per step"], table),
        "",
        f"Ratio channel / closed: {per / c_per:.2f}.",
    ]
    with open(os.path.join(ROOT, "bench", "channel.md"), "w") as f:
        f.write("\n".join(report) + "\n")
    print("\n".join(report))
    subprocess.run(["rm", "-rf", WORK], check=True)


if __name__ == "__main__":
    main()
