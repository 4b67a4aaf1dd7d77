"""Table and CSV of scripts/bench-saturation from its output directories."""
import csv
import json
import math
import statistics
import sys

CHI0, MS, RATIO = 3.0, 1.0, (1.0 / 4.0) ** 2


def magnetization(law, h):
    if law == "frohlich-kennelly":
        return CHI0 * MS * h / (MS + CHI0 * h)
    x = 3 * CHI0 * h / MS
    return MS * (1 / math.tanh(x) - 1 / x if x > 1e-4 else x / 3)


def secant(law, b):
    """b / H with H + M(H) = b, by bisection."""
    if law == "linear":
        return 1 + CHI0
    lo, hi = 0.0, b
    for _ in range(200):
        h = 0.5 * (lo + hi)
        lo, hi = (h, hi) if h + magnetization(law, h) < b else (lo, h)
    return b / (0.5 * (lo + hi))


def exact(law, b0):
    """The interior B: mu = secant(B_in(mu)), B_in = 2 mu b0 / ((mu + 1) + (mu - 1) (a/R)^2)."""
    b_in = lambda mu: 2 * mu * b0 / ((mu + 1) + (mu - 1) * RATIO)
    lo, hi = 1.0, 1.0 + CHI0
    for _ in range(200):
        mu = 0.5 * (lo + hi)
        lo, hi = (lo, mu) if mu > secant(law, b_in(mu)) else (mu, hi)
    return b_in(0.5 * (lo + hi))


def main():
    work, repeat, load = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    md = open("bench/saturation.md", "w")

    def say(line=""):
        print(line)
        md.write(line + "\n")

    say(f"\nSaturating cylinder, 16 elements per diameter, 2 ranks, median of {repeat} runs, load average {load}\n")
    say("| law | B0 / (mu0 Ms) | Picard sweeps | Krylov iterations | magnetics [s] | x linear | mean-B error |")
    say("|---|---|---|---|---|---|---|")
    out = csv.writer(open("bench/saturation.csv", "w"))
    out.writerow(["law", "b0", "sweeps", "krylov", "magnetic_s", "vs_linear", "error"])
    linear = {}
    for law in ["linear", "frohlich-kennelly", "langevin"]:
        for b0 in ["0.1", "1.0", "10.0"]:
            runs = [json.load(open(f"{work}/out-{law}-{b0}-{r}/run.json")) for r in range(1, repeat + 1)]
            t = statistics.median(d["phases"]["magnetic_assembly"] + d["phases"]["magnetic_solve"] for d in runs)
            d = runs[0]
            picard = d.get("magnetic_picard") or {"sweeps": 0}
            krylov = d["ksp"]["magnetic"]["iterations"] if law == "linear" else picard["krylov"]
            if law == "linear":
                linear[b0] = t
            want = exact(law, float(b0))
            err = abs(d["particles"][0]["mean_b"][0] - want) / want
            ratio = t / linear[b0]
            say(f"| {law} | {b0} | {picard['sweeps']} | {krylov} | {t:.3f} | {ratio:.1f} | {100 * err:.2f} % |")
            out.writerow([law, b0, picard["sweeps"], krylov, t, ratio, err])
    print("\nwritten bench/saturation.md, bench/saturation.csv")


if __name__ == "__main__":
    main()
