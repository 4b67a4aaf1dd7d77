"""Print N [[particles]] tables: disks of radius A placed by seeded random sequential addition in
the box [X0, X1] x [Y0, Y1], at least GAP apart; EXTRA lines (e.g. 'mu_r = 2.0') go in each table.

    python3 scripts/lib/place_beads.py N A SEED X0 X1 Y0 Y1 GAP 'mu_r = 2.0' >> case.toml
"""
import math
import random
import sys


def place(n, a, seed, box, gap):
    rng = random.Random(seed)
    (x0, x1), (y0, y1) = box
    centres = []
    for _ in range(1000 * n):
        if len(centres) == n:
            return centres
        x = x0 + a + rng.random() * (x1 - x0 - 2 * a)
        y = y0 + a + rng.random() * (y1 - y0 - 2 * a)
        if all(math.hypot(x - cx, y - cy) >= 2 * a + gap for cx, cy in centres):
            centres.append((x, y))
    sys.exit(f"could not place {n} particles of radius {a} in {box}")


def main():
    n, a, seed = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
    box = ((float(sys.argv[4]), float(sys.argv[5])), (float(sys.argv[6]), float(sys.argv[7])))
    gap, extra = float(sys.argv[8]), sys.argv[9:]
    for x, y in place(n, a, seed, box, gap):
        print(f"[[particles]]\ncenter = [{x:.6f}, {y:.6f}]\nradius = {a}")
        for line in extra:
            print(line)


if __name__ == "__main__":
    main()
