"""Run the reference cases with an earlier build and this one (1 rank each) and compare their
particles.csv column by column (scripts/verify-same)."""
import csv
import os
import subprocess
import sys

from common import BINARY, ENV, ROOT, load_average, markdown_table, write_csv

CASES = [  # (name, case file, extra flags, stokes_method)
    ("chain, 100 steps", "cases/chain-ma0.002.toml", ["--steps", "100"], None),
    ("wire", "cases/wire-single.toml", [], None),
    ("exact benchmark", "cases/wire-cylinder-exact.toml", [], None),
    ("exact benchmark, ring-schur", "cases/wire-cylinder-exact.toml", [], "ring-schur"),
    ("two particles, 20 steps", "cases/two-particles-theta45-coarse.toml", ["--steps", "20"], None),
]
COLUMNS = ["x", "y", "theta", "u", "v", "omega", "fx", "fy", "torque"]


def run(binary, case, flags, out):
    cmd = [binary, case, "--output", out, "--force", *flags]
    r = subprocess.run(cmd, env=dict(ENV, OPENBLAS_NUM_THREADS="1"), capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"{binary} failed on {case}:\n{r.stderr}")
    with open(os.path.join(out, "particles.csv")) as f:
        return list(csv.DictReader(f))


def case_file(path, method, work, name):
    if method is None:
        return os.path.join(ROOT, path)
    with open(os.path.join(ROOT, path)) as f:
        text = f.read()
    out = os.path.join(work, name.replace(" ", "_").replace(",", "") + ".toml")
    line = f'stokes_method = "{method}"'
    text = text.replace("[solver]\n", f"[solver]\n{line}\n") if "[solver]" in text else \
        text + f"\n[solver]\n{line}\n"
    with open(out, "w") as f:
        f.write(text)
    return out


def worst(a, b):
    """Largest |a - b| over every row, relative to the column's largest |a|."""
    w = 0.0
    for k in COLUMNS:
        scale = max(abs(float(r[k])) for r in a) or 1.0
        w = max(w, max(abs(float(x[k]) - float(y[k])) for x, y in zip(a, b)) / scale)
    return w


def main():
    earlier, rev, work = sys.argv[1:4]
    rows = []
    for name, path, flags, method in CASES:
        case = case_file(path, method, work, name)
        a = run(earlier, case, flags, os.path.join(work, "a"))
        b = run(BINARY, case, flags, os.path.join(work, "b"))
        same = len(a) == len(b) and all(x == y for x, y in zip(a, b))
        diff = worst(a, b) if len(a) == len(b) else float("inf")
        rows.append([name, len(b), "yes" if same else "no", f"{diff:.1e}"])
        print(f"{name}: {len(b)} rows, bit-identical {same}, largest relative difference {diff:.1e}")
    head = ["case", "particles.csv rows", "bit-identical", "largest difference / column scale"]
    out = os.path.join(ROOT, "verify", "same")
    os.makedirs(out, exist_ok=True)
    write_csv(os.path.join(out, "results.csv"), head, rows)
    with open(os.path.join(out, "results.md"), "w") as f:
        f.write(f"# This checkout against {rev}\n\n`scripts/verify-same {rev}`: both builds on "
                f"1 rank, OPENBLAS_NUM_THREADS=1 (load {load_average()}).\n\n")
        f.write(markdown_table(head, rows) + "\n")
    if any(float(r[3]) > 1e-12 for r in rows):
        sys.exit("verify-same: results differ by more than 1e-12")


if __name__ == "__main__":
    main()
