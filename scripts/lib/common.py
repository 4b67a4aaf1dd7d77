"""Shared helpers of the verification and benchmark scripts: run magsim-mpi on a case text,
read run.json / fields.h5, write Markdown tables and CSV."""
import csv
import json
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BINARY = os.environ.get("MAGSIM_BINARY") or os.path.join(ROOT, "target", "release", "magsim-mpi")
ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
           OMP_NUM_THREADS="1")
MPIRUN = ["mpirun", "--oversubscribe", "--bind-to", "none", "--mca", "mpi_yield_when_idle", "1"]


def run_case(text, ranks=2, petsc=(), workdir=None, name="case", flags=()):
    """Run a case given as TOML text with magsim-mpi's command-line `flags` (e.g. `--steps N`)
    and the PETSc options `petsc`; return (run.json dict, output directory)."""
    workdir = workdir or tempfile.mkdtemp(prefix="magsim-")
    os.makedirs(workdir, exist_ok=True)  # out/ does not exist in a fresh clone
    case = os.path.join(workdir, name + ".toml")
    out = os.path.join(workdir, name)
    with open(case, "w") as f:
        f.write(text)
    cmd = MPIRUN + ["-n", str(ranks), BINARY, case, "--output", out, "--force", *flags]
    if petsc:
        cmd += ["--"] + list(petsc)
    r = subprocess.run(cmd, env=ENV, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"magsim-mpi failed on {name}:\n{r.stdout}\n{r.stderr}")
    with open(os.path.join(out, "run.json")) as f:
        return json.load(f), out


# A fixed-mesh scheme: ([stokes] keys, [mesh] keys), both spelled out whichever is the default.
PAPER_SCHEME = ('constraint = "ring"\nmagnetic_load = "volume"\n', 'permeability = "sampled"\n')
DEFAULT_SCHEME = ('constraint = "area"\nmagnetic_load = "rigid"\n', 'permeability = "smoothed"\n')


def with_scheme(text, scheme, stokes_extra=""):
    """`text` with the scheme's [stokes] and [mesh] keys (sections added if missing)."""
    stokes, mesh = scheme
    stokes += stokes_extra
    for section, keys in (("stokes", stokes), ("mesh", mesh)):
        if not keys:
            continue
        head = f"[{section}]\n"
        text = text.replace(head, head + keys, 1) if head in text else text + head + keys
    return text


def replace_keys(text, **keys):
    """Set `key = value` lines of a case text (first occurrence of each key)."""
    lines = text.splitlines()
    for key, value in keys.items():
        for i, line in enumerate(lines):
            if line.split("=")[0].strip() == key:
                lines[i] = f"{key} = {value}"
                break
        else:
            raise KeyError(key)
    return "\n".join(lines) + "\n"


def markdown_table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def write_csv(path, header, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def ensure_python_packages(*names):
    """Install PyPI packages the scripts need (h5py, matplotlib) if they are missing."""
    import importlib
    missing = [n for n in names if importlib.util.find_spec(n) is None]
    if missing:
        subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", *missing], check=True)


def load_average():
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def git_commit():
    """The checkout's short commit, for a bench's header."""
    return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                          text=True).stdout.strip()


def suspension(n, phi, cells):
    """A seeded random suspension of n particles at area fraction phi on a cells x cells mesh
    (case text)."""
    out = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "lib", "make_suspension.py"),
                          str(n), str(phi), "2008", "4"], capture_output=True, text=True, check=True).stdout
    out = re.sub(r"nx = \d+\nny = \d+", f"nx = {cells}\nny = {cells}", out)
    return out.replace("t_end = 1.0", "t_end = 100.0")


def run_with_rss(text, ranks, steps, name, workdir, petsc=()):
    """(run.json, peak RSS per rank [MB]) of `steps` steps of a case given as text, with the
    PETSc options `petsc`."""
    os.makedirs(workdir, exist_ok=True)
    case = os.path.join(workdir, name + ".toml")
    out = os.path.join(workdir, f"{name}-{ranks}-{steps}")
    with open(case, "w") as f:
        f.write(text)
    cmd = MPIRUN + ["-n", str(ranks), "/usr/bin/time", "-f", "RSS %M", BINARY, case,
                    "--output", out, "--force", "--steps", str(steps)]
    cmd += ["--"] + list(petsc) if petsc else []
    # Once in a long run mpirun's stderr came back without /usr/bin/time's lines: run again.
    for _ in range(3):
        r = subprocess.run(cmd, env=ENV, capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"{name} failed:\n{r.stderr[-3000:]}")
        rss = [int(m) / 1024 for m in re.findall(r"RSS (\d+)", r.stderr)]
        if rss:
            with open(os.path.join(out, "run.json")) as f:
                return json.load(f), rss
    sys.exit(f"{name}: no peak RSS in the output of /usr/bin/time:\n{r.stderr[-3000:]}")


def write_bench_table(stem, title, md_header, csv_header, rows, csv_rows=None):
    """Print the Markdown table of `rows` and write it to bench/<stem>.md under `title`, with the
    load at the end, and `csv_rows` (default: the same rows) to bench/<stem>.csv."""
    md = markdown_table(md_header, rows)
    footer = f"load average at the end {load_average()}"
    print("\n" + md + "\n\n" + footer)
    os.makedirs(os.path.join(ROOT, "bench"), exist_ok=True)
    with open(os.path.join(ROOT, "bench", stem + ".md"), "w") as f:
        f.write(f"{title}\n\n{md}\n\n{footer}\n")
    write_csv(os.path.join(ROOT, "bench", stem + ".csv"), csv_header, rows if csv_rows is None else csv_rows)
