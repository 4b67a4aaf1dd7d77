"""Speed against error on the paper's wire case (cases/wire-single*.toml), 2 ranks.

For regular meshes M1–M4 and finer (up to > 1M Stokes DOFs) and for the boundary-fitted
reference: the wall time of the coupled solve (magnetics + Stokes, the first solve and a later
time step, the monolithic LDLᵀ) against the relative error of U versus the finest fitted mesh,
for the paper's fixed-mesh scheme and the default one side by side (docs/method.md, "Fixed-mesh
accuracy"). Writes bench/speed-error.{md,csv}, bench/speed-error.png (log–log) and prints a
Markdown table."""
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
from common import (DEFAULT_SCHEME, PAPER_SCHEME, ROOT, ensure_python_packages, load_average,
                    markdown_table, replace_keys, run_case, with_scheme, write_csv)

ensure_python_packages("matplotlib")
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

REGULAR = open(os.path.join(ROOT, "cases", "wire-single.toml")).read()
FITTED = open(os.path.join(ROOT, "cases", "wire-single-fitted.toml")).read()
MESHES = {"M1": 34, "M2": 68, "M3": 102, "M4": 136, "M6": 204, "M10": 340}
# The paper's scheme and the default: the filled particle, the rigid magnetic load, mu_r smoothed.
SCHEMES = {"paper": PAPER_SCHEME, "default": DEFAULT_SCHEME}
PHASES = ("magnetic_assembly", "magnetic_solve", "stokes_assembly", "stokes_solve")


def solve_time(info):
    return sum(info["phases"].get(k, 0.0) for k in PHASES)


def timed(text, name):
    """(U, DOFs, first solve [s], later step [s]) of a case."""
    first, _ = run_case(replace_keys(text, t_end="0.0"), name=name + "-0")
    # Later steps from two time-stepping runs: a run of 0 steps is a single solve (PETSc's own
    # MUMPS ordering), while a time-stepping run pays the fixed pivot order's nested dissection
    # once at its first solve; 4 steps minus 1 step cancels that and leaves 3 later steps.
    one, _ = run_case(replace_keys(text, t_end="0.02"), name=name + "-1")
    four, _ = run_case(replace_keys(text, t_end="0.08"), name=name + "-4")
    later = (solve_time(four) - solve_time(one)) / 3
    u = first["particles"][0]["velocity"][0]
    return u, first["dofs"]["stokes"] + first["dofs"]["multipliers"], solve_time(first), later


def main():
    os.makedirs(os.path.join(ROOT, "bench"), exist_ok=True)
    load = load_average()
    ref_info, _ = run_case(replace_keys(FITTED, n=128), name="fitted-ref")
    u_ref = ref_info["particles"][0]["velocity"][0]
    rows = []
    for n in (16, 32, 64):
        info, _ = run_case(replace_keys(FITTED, n=n), name=f"fitted{n}")
        u = info["particles"][0]["velocity"][0]
        rows.append(("fitted", f"n={n}", "fitted", info["dofs"]["stokes"], u,
                     abs(u - u_ref) / u_ref, solve_time(info), float("nan")))
    for name, m in MESHES.items():
        for scheme, keys in SCHEMES.items():
            u, dofs, first, later = timed(with_scheme(replace_keys(REGULAR, nx=m, ny=m), keys), f"{name}-{scheme}")
            rows.append(("regular", name, scheme, dofs, u, abs(u - u_ref) / u_ref, first, later))
            print(f"{name} {scheme}: DOFs {dofs}, U {u:.6e}, error {abs(u - u_ref) / u_ref:.2e}, "
                  f"first {first:.2f} s, later step {later:.2f} s", flush=True)
    header = ["mesh", "name", "scheme", "dofs", "U", "rel_error", "first_solve_s", "later_step_s"]
    write_csv(os.path.join(ROOT, "bench", "speed-error.csv"), header, rows)
    title = (f"Speed against error, wire case, 2 ranks, reference U = {u_ref:.9e} (fitted n = 128), "
             f"load average {load}")
    table = markdown_table(["mesh", "", "scheme", "DOFs", "error of U", "first solve [s]", "later step [s]"],
                           [(r[0], r[1], r[2], f"{r[3]:,}", f"{r[5]:.2e}", f"{r[6]:.2f}",
                             "—" if r[7] != r[7] else f"{r[7]:.2f}") for r in rows])
    print(f"\n{title}\n\n{table}")
    with open(os.path.join(ROOT, "bench", "speed-error.md"), "w") as f:
        f.write(f"# scripts/bench-speed-error\n\n{title}\n\n{table}\n")
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for (mesh, scheme), style in {("regular", "paper"): "o-", ("regular", "default"): "s-",
                                  ("fitted", "fitted"): "^-"}.items():
        sel = [r for r in rows if r[0] == mesh and r[2] == scheme]
        label = "boundary-fitted" if mesh == "fitted" else f"regular, {scheme} scheme"
        ax.loglog([r[6] for r in sel], [r[5] for r in sel], style, label=f"{label}, first solve")
        if mesh == "regular":
            ax.loglog([r[7] for r in sel], [r[5] for r in sel], style, alpha=0.5,
                      label=f"{label}, later step")
    ax.set_xlabel("wall time per coupled solve on 2 ranks [s]")
    ax.set_ylabel("relative error of U")
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(ROOT, "bench", "speed-error.png"), dpi=120)


if __name__ == "__main__":
    main()
