"""Chain runs of §5.2: read particles.csv / contacts.csv of a chain output and classify it."""
import csv
import math


def read_tracks(out):
    """{id: [(t, x, y), ...]} from particles.csv."""
    tracks = {}
    with open(f"{out}/particles.csv") as f:
        for r in csv.DictReader(f):
            tracks.setdefault(int(r["id"]), []).append((float(r["t"]), float(r["x"]), float(r["y"])))
    return tracks


def read_chains(out):
    """[(t, gap, chains)] from contacts.csv."""
    with open(f"{out}/contacts.csv") as f:
        return [(float(r["t"]), float(r["gap"]), int(r["chains"])) for r in csv.DictReader(f)]


def rotation_of_first(tracks, center=(0.5, 0.5)):
    """Unwrapped angle swept by the first particle about the cavity centre [rad]."""
    total, prev = 0.0, None
    for _, x, y in tracks[0]:
        a = math.atan2(y - center[1], x - center[0])
        if prev is not None:
            d = (a - prev + math.pi) % (2 * math.pi) - math.pi
            total += d
        prev = a
    return total


def classify(out, radius=0.025):
    """Summary numbers of one chain run."""
    tracks, chains = read_tracks(out), read_chains(out)
    counts = [c for _, _, c in chains]
    peak = max(counts)
    first_split = next((i for i, c in enumerate(counts) if c >= 2), None)
    reformed = first_split is not None and any(c == 1 for c in counts[first_split:])
    x0, y0 = tracks[0][0][1:]
    x1, y1 = tracks[0][-1][1:]
    return {
        "t_end": chains[-1][0],
        "max_chains": peak,
        "final_chains": counts[-1],
        "reformed": reformed,
        "min_gap": min(g for _, g, _ in chains),
        "rotation_deg": math.degrees(rotation_of_first(tracks)),
        "displacement_over_a": math.hypot(x1 - x0, y1 - y0) / radius,
    }


# The paper's regimes (§5.2.2) as checks on `classify`'s numbers.
REGIMES = {
    "0.0005": ("one chain, rotating with a phase lag",
               lambda s: s["max_chains"] == 1 and abs(s["rotation_deg"]) > 90),
    "0.002": ("breaks into two and re-forms",
              lambda s: s["max_chains"] >= 2 and s["reformed"]),
    "0.005": ("breaks into three", lambda s: s["max_chains"] >= 3),
    "0.1": ("hardly rotates", lambda s: abs(s["rotation_deg"]) < 15 and s["displacement_over_a"] < 2),
}
