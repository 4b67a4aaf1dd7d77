"""The paper's §4 verification on our wire case (cases/wire-single*.toml): the fitted reference
under refinement (Table 1), the error of U on M3 against the number of collocation points
(Fig. 4), the error of U on M1–M4, and By, u, p along y = 0 and the shear rate along x = 0
against the fitted reference (Figs. 6–9). Writes verify/wire/*.csv, *.png and results.md
(VERIFY_WIRE_OUT=DIR writes them to DIR instead: scripts/test --long)."""
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
from common import (DEFAULT_SCHEME, PAPER_SCHEME, ROOT, ensure_python_packages, load_average,
                    markdown_table, replace_keys, run_case, with_scheme, write_csv)

ensure_python_packages("h5py", "matplotlib")
import h5py  # noqa: E402
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

OUT = os.environ.get("VERIFY_WIRE_OUT") or os.path.join(ROOT, "verify", "wire")
# The paper's scheme (§3): the rigid ring, the body force of eq. (33), mu_r sampled (eq. 6);
# DEFAULT: the filled particle, the rigid magnetic load, mu_r smoothed. Both spelled out.
CASE = open(os.path.join(ROOT, "cases", "wire-single.toml")).read()
REGULAR = with_scheme(CASE, PAPER_SCHEME)
DEFAULT = with_scheme(CASE, DEFAULT_SCHEME)
FITTED = open(os.path.join(ROOT, "cases", "wire-single-fitted.toml")).read()
MESHES = {"M1": 34, "M2": 68, "M3": 102, "M4": 136}


def line_profiles(out):
    """Nodal fields along y = 0 (By, u_x, p) and x = 0 (shear rate)."""
    with h5py.File(os.path.join(out, "fields.h5")) as f:
        x = f["mesh/nodes"][:]
        s = f["steps/0"]
        b, u, p, g = s["B"][:], s["u"][:], s["p"][:], s["shear_rate"][:]
    on_x = [i for i in range(len(x)) if abs(x[i][1]) < 1e-9]
    on_y = [i for i in range(len(x)) if abs(x[i][0]) < 1e-9]
    on_x.sort(key=lambda i: x[i][0])
    on_y.sort(key=lambda i: x[i][1])
    return {
        "By": ([x[i][0] for i in on_x], [b[i][1] for i in on_x]),
        "u": ([x[i][0] for i in on_x], [u[i][0] for i in on_x]),
        "p": ([x[i][0] for i in on_x], [p[i] for i in on_x]),
        "shear_rate": ([x[i][1] for i in on_y], [g[i] for i in on_y]),
    }


def main():
    os.makedirs(OUT, exist_ok=True)
    report = [f"# Wire verification (paper §4)\n\nLoad average at start: {load_average()}\n"]
    # Table 1: the fitted reference under refinement.
    fitted = []
    for n in (8, 16, 32, 64, 128):
        info, out = run_case(replace_keys(FITTED, n=n), name=f"fitted{n}")
        fitted.append((n, info["particles"][0]["velocity"][0], info["dofs"]["stokes"], out))
    u_ref = fitted[-1][1]
    rows = [(f"Mbf n={n}", f"{u:.9e}", f"{abs(u - u_ref) / u_ref:.1e}" if n != 128 else "—", d)
            for n, u, d, _ in fitted]
    write_csv(os.path.join(OUT, "table1_fitted.csv"), ["n", "U", "dofs"],
              [(n, u, d) for n, u, d, _ in fitted])
    report += ["## Fitted reference under refinement (like Table 1)\n",
               markdown_table(["mesh", "U_bf", "|U - U_finest|/U_finest", "Stokes DOFs"], rows), ""]
    # Regular meshes M1–M4 at two points per element length: the paper's scheme and the default.
    rows = {}
    for scheme, case in (("paper", REGULAR), ("default", DEFAULT)):
        rows[scheme] = []
        for name, m in MESHES.items():
            info, out = run_case(replace_keys(case, nx=m, ny=m), name=name)
            u = info["particles"][0]["velocity"][0]
            points = info["dofs"]["multipliers"] // 2
            rows[scheme].append((name, m, points, u, (u - u_ref) / u_ref,
                                 info["phases"]["stokes_solve"], out))
    regular, default = rows["paper"], rows["default"]
    write_csv(os.path.join(OUT, "regular_meshes.csv"),
              ["scheme", "mesh", "n", "points", "U", "rel_error"],
              [(k, *r[:5]) for k, rs in rows.items() for r in rs])
    report += ["## Regular meshes against the finest fitted reference\n",
               "`paper`: the rigid ring, the body force of eq. (33), μ_r sampled; "
               "`default`: the filled particle, the rigid magnetic load, the smoothed μ_r "
               "(docs/method.md). Points: collocation points, all rings.\n",
               markdown_table(["scheme", "mesh", "elements", "points", "U", "relative error",
                               "Stokes solve [s]"],
                              [(k, r[0], f"{r[1]}²", r[2], f"{r[3]:.7e}", f"{r[4]:+.3e}",
                                f"{r[5]:.2f}") for k, rs in rows.items() for r in rs]), ""]
    # Fig. 4: error on M3 against N_cp.
    sweep = []
    for ncp in (32, 48, 64, 96, 128, 160, 192, 256):
        text = REGULAR.replace("collocation_density = 2.0", f"collocation_points = {ncp}")
        info, _ = run_case(text, name=f"ncp{ncp}")
        u = info["particles"][0]["velocity"][0]
        sweep.append((ncp, u, abs(u - u_ref) / u_ref))
    write_csv(os.path.join(OUT, "fig4_ncp.csv"), ["ncp", "U", "rel_error"], sweep)
    report += ["## Error of U on M3 against the number of collocation points (like Fig. 4)\n",
               markdown_table(["N_cp", "U", "relative error"],
                              [(n, f"{u:.7e}", f"{e:.3e}") for n, u, e in sweep]), ""]
    plt.figure(figsize=(5, 3.5))
    plt.plot([s[0] for s in sweep], [s[2] for s in sweep], "o-")
    plt.xlabel("N_cp (collocation points)")
    plt.ylabel("relative error in U")
    plt.title("M3 (102×102): error against N_cp")
    plt.tight_layout()
    plt.savefig(os.path.join(OUT, "fig4_ncp.png"), dpi=120)
    # Figs. 6–9: profiles.
    ref = line_profiles(fitted[-1][3])
    profiles = {name: line_profiles(r[6]) for name, r in zip(MESHES, regular)}
    for key, label, axis in (("By", "B_y", "x"), ("u", "u", "x"), ("p", "p", "x"),
                             ("shear_rate", "shear rate", "y")):
        plt.figure(figsize=(5, 3.5))
        plt.plot(*ref[key], "k-", lw=2, label="boundary-fitted")
        for name, prof in profiles.items():
            plt.plot(*prof[key], "--", lw=1, label=name)
            write_csv(os.path.join(OUT, f"profile_{key}_{name}.csv"), [axis, key],
                      list(zip(*prof[key])))
        write_csv(os.path.join(OUT, f"profile_{key}_fitted.csv"), [axis, key], list(zip(*ref[key])))
        plt.xlabel(axis)
        plt.ylabel(label)
        plt.legend(fontsize=7)
        plt.tight_layout()
        plt.savefig(os.path.join(OUT, f"profile_{key}.png"), dpi=120)
    report.append("Profiles: profile_By.png, profile_u.png, profile_p.png (y = 0), "
                  "profile_shear_rate.png (x = 0), with the CSV behind each.\n")
    text = "\n".join(report)
    with open(os.path.join(OUT, "results.md"), "w") as f:
        f.write(text)
    print(text)
    # Exit non-zero if the paper's scheme does not converge toward the reference, or the
    # default scheme misses the bounds of docs/verification.md (M3 0.2 %, M4 0.12 %).
    errs = [abs(r[4]) for r in regular]
    if not all(b < a for a, b in zip(errs, errs[1:])) or errs[-1] > 0.01:
        sys.exit(f"regular-mesh errors do not converge: {errs}")
    ours = [abs(r[4]) for r in default]
    if ours[2] > 0.002 or ours[3] > 0.0012 or max(ours) > 0.008:
        sys.exit(f"the default scheme misses its bounds on M1-M4: {ours}")


main()
