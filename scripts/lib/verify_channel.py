"""A neutrally buoyant disk on the centreline of a Poiseuille channel (scripts/verify-channel):
the regular-mesh velocity against the boundary-fitted reference of the same square channel
[-1, 1]^2 (inflow of mean 1 on the left, do-nothing outflow on the right, walls above and
below; disk radius 0.25 at the centre, no field). The fitted reference is checked at n = 32,
64, 128; the regular mesh runs at 4 to 64 elements per diameter, and the observed order of
its error is reported. Writes verify/channel/{results.md,errors.csv}."""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
from common import ROOT, load_average, markdown_table, run_case, write_csv

OUT = os.path.join(ROOT, "verify", "channel")
RADIUS = 0.25


def case(mesh):
    return ('[domain]\nkind = "rectangle"\nx = [-1.0, 1.0]\ny = [-1.0, 1.0]\n'
            f'[mesh]\n{mesh}\n[field]\nkind = "uniform"\nb0 = [0.0, 0.0]\n'
            '[flow]\nleft = { kind = "inflow", mean = 1.0 }\nright = { kind = "outflow" }\n'
            f'[[particles]]\ncenter = [0.0, 0.0]\nradius = {RADIUS}\nmu_r = 1.0\n')


def velocity(mesh, ranks=2):
    info, _ = run_case(case(mesh), ranks=ranks, name="channel")
    p = info["particles"][0]["velocity"]
    return p, info["wall_s"], info["dofs"]["stokes"]


def main():
    os.makedirs(OUT, exist_ok=True)
    load = load_average()
    fitted = {n: velocity(f'kind = "fitted"\nn = {n}')[0][0] for n in (32, 64, 128)}
    ref = fitted[128]
    rows, csv_rows, last = [], [], None
    for per_d in (4, 8, 16, 32, 64):
        n = int(per_d * 2 / (2 * RADIUS))
        u, wall, dofs = velocity(f"nx = {n}\nny = {n}")
        err = (u[0] - ref) / ref
        order = "" if last is None else f"{math.log(abs(last / err), 2):.2f}"
        last = err
        rows.append([per_d, f"{n}²", dofs, f"{u[0]:.8f}", f"{100 * err:+.4f} %", order,
                     f"{abs(u[1]):.1e}", f"{abs(u[2]):.1e}", f"{wall:.2f}"])
        csv_rows.append([per_d, n, dofs, u[0], u[1], u[2], err, wall])
    write_csv(os.path.join(OUT, "errors.csv"),
              ["elements_per_diameter", "n", "stokes_dofs", "u", "v", "omega", "u_error",
               "wall_s"], csv_rows)
    report = [
        "# A disk on the centreline of a Poiseuille channel",
        "",
        f"`scripts/verify-channel`; 2 ranks, load average at start {load}.",
        "",
        "Square channel [-1, 1]², inflow of mean speed 1 (parabolic) on the left, do-nothing",
        "outflow on the right, walls above and below; a neutrally buoyant disk of radius 0.25 at",
        "the centre, no field. Reference: the boundary-fitted mesh of the same channel.",
        "",
        markdown_table(["fitted n", "U"], [[n, f"{v:.10f}"] for n, v in fitted.items()]),
        "",
        markdown_table(["elements per diameter", "mesh", "Stokes DOFs", "U", "U error",
                        "order", "|V|", "|ω|", "wall [s]"], rows),
        "",
        "V and ω vanish by symmetry; the order is log2 of the ratio of successive errors.",
    ]
    with open(os.path.join(OUT, "results.md"), "w") as f:
        f.write("\n".join(report) + "\n")
    print("\n".join(report))


if __name__ == "__main__":
    main()
