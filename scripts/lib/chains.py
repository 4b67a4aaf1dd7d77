"""Chain runs of §5.2: read particles.csv / contacts.csv of a chain output and classify it."""
import csv
import json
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


def angles_of_first(tracks, center=(0.5, 0.5)):
    """Unwrapped angle of the first particle about the cavity centre at each sample [rad]."""
    total, prev, angles = 0.0, None, []
    for _, x, y in tracks[0]:
        a = math.atan2(y - center[1], x - center[0])
        if prev is not None:
            total += (a - prev + math.pi) % (2 * math.pi) - math.pi
        prev = a
        angles.append(total)
    return angles


def rotation_of_first(tracks, center=(0.5, 0.5)):
    """Unwrapped angle swept by the first particle about the cavity centre [rad]."""
    return angles_of_first(tracks, center)[-1]


def reversals(angles, threshold=math.radians(1.0)):
    """How often a motion along `angles` turns back by more than `threshold` (forward and
    backward oscillation; smaller wiggles are ignored). The first move beyond the threshold
    sets the direction; each later turn-back beyond it counts."""
    count, direction, extreme = 0, 0, angles[0]
    for a in angles:
        if direction == 0:
            if abs(a - extreme) > threshold:
                direction, extreme = (1 if a > extreme else -1), a
        elif (a - extreme) * direction > 0:
            extreme = a
        elif abs(a - extreme) > threshold:
            count += 1
            direction, extreme = -direction, a
    return count


def pieces_at_gap(tracks, radius, gap):
    """Sizes of the pieces (sorted, smallest first) at every output sample when two particles
    belong to one piece below `gap` (union-find over the pairs)."""
    ids = sorted(tracks)
    pieces = []
    for k in range(min(len(tracks[i]) for i in ids)):
        pts = [tracks[i][k][1:] for i in ids]
        parent = list(range(len(pts)))

        def root(i):
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i
        for i in range(len(pts)):
            for j in range(i + 1, len(pts)):
                if math.dist(pts[i], pts[j]) - 2 * radius < gap:
                    parent[root(i)] = root(j)
        roots = [root(i) for i in range(len(pts))]
        pieces.append(tuple(sorted(roots.count(r) for r in set(roots))))
    return pieces


def counts_at_gap(tracks, radius, gap):
    """Chains at every output sample when two particles count as one chain below `gap` (the
    run's own count, contacts.csv, uses contact.chain_gap)."""
    return [len(p) for p in pieces_at_gap(tracks, radius, gap)]


def chain_gap(out, radius):
    """The run's chain gap, run.json `contact.chain_gap`. Runs written before that key existed
    get the default it then had, 2ρ with ρ = min(h/2, a/4) (those cases set neither
    `contact.chain_gap` nor `contact.range`)."""
    with open(f"{out}/run.json") as f:
        info = json.load(f)
    gap = info["contact"].get("chain_gap")
    return gap if gap is not None else 2 * min(info["mesh"]["h"] / 2, radius / 4)


def coarse_chain_text(text):
    """The coarse twin (n = 80, 4 elements per diameter) of a shipped chain case, as
    tests/common::coarse_chain_text makes it: g* doubles with h (at h = 0.5a a held gap of 0.05a
    let the zig-zag grow)."""
    return text.replace("n = 136", "n = 80").replace("min_gap = 0.00125", "min_gap = 0.0025")


def multi_summary(pieces):
    """Chains of two or more particles (a particle shed on its own is not a chain): the largest
    count, the most frequent one over the second half of the run, and the final piece sizes."""
    multi = [sum(1 for n in p if n >= 2) for p in pieces]
    late = multi[len(multi) // 2:]
    return {"max": max(multi), "late_mode": max(set(late), key=late.count), "final_sizes": pieces[-1]}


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
        "reversals": reversals(angles_of_first(tracks)),
        # Pieces that stay within one radius of each other (a breathing chain, whose pairs open
        # and close every half field period, is one chain by this count).
        "loose": loose_summary(counts_at_gap(tracks, radius, radius)),
        "multi": multi_summary(pieces_at_gap(tracks, radius, chain_gap(out, radius))),
    }


def loose_summary(counts):
    """Largest count and the fraction of samples with one chain."""
    return {"max_chains": max(counts), "one_chain_fraction": counts.count(1) / len(counts)}


def breaks_and_reforms(s):
    """Broken into two or more chains, and one chain again later."""
    return s["max_chains"] >= 2 and s["reformed"]


def splits_in_two_and_reforms(s):
    """One chain again after the break-up, and two chains of two or more particles most of
    the second half of the run (particles shed on their own are not chains)."""
    return s["reformed"] and s["multi"]["late_mode"] == 2


# The paper's regimes (§5.2.2) as checks on `classify`'s numbers.
REGIMES = {
    "0.0005": ("one chain, rotating with a phase lag",
               lambda s: s["max_chains"] == 1 and abs(s["rotation_deg"]) > 90),
    "0.002": ("breaks into two and re-forms", splits_in_two_and_reforms),
    # The paper's Ma = 0.002 regime at the Mason number our held gap makes equivalent
    # (cases/chain-ma0.00138.toml); checked by the earlier rule, with which its run was made.
    "0.00138": ("breaks and re-forms (the paper's Ma = 0.002, held-gap corrected)", breaks_and_reforms),
    "0.005": ("breaks into three", lambda s: s["multi"]["late_mode"] == 3),
    "0.01": ("rotates counter-clockwise overall, forward and backward",
             lambda s: s["rotation_deg"] > 0 and s["reversals"] >= 10),
    "0.1": ("hardly rotates", lambda s: abs(s["rotation_deg"]) < 15 and s["displacement_over_a"] < 2),
}


if __name__ == "__main__":
    # python3 scripts/lib/chains.py OUT... : chain counts of finished chain runs (a = 0.025), the
    # run's own (contacts.csv, at contact.chain_gap) and for wider gaps.
    import sys

    def report(out, label, c, times):
        first = next((t for t, n in zip(times, c) if n > 1), None)
        print(f"{out}: {label}: first break t* = {first}, max {max(c)}, final {c[-1]}, "
              f"one chain in {100 * c.count(1) / len(c):.0f} % of samples")
    for out in sys.argv[1:]:
        own = read_chains(out)
        report(out, "the run's count", [n for _, _, n in own], [t for t, _, _ in own])
        tracks = read_tracks(out)
        times = [t for t, _, _ in tracks[0]]
        for f in (0.5, 1.0, 1.5):
            report(out, f"gap < {f} a", counts_at_gap(tracks, 0.025, f * 0.025), times)
