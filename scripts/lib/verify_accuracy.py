"""Where the fixed-mesh particle velocity loses its accuracy, and what the default scheme
recovers (scripts/verify-accuracy): the error of U split into the error of the
magnetic force F and the error of the mobility M (the drag of a disk driven by a prescribed
force, no field), since U = M F for one particle.

(a) The exact coupled benchmark (circular cavity R = 4, disk a = 1, mu_r = 2, a wire with its
    images at d = 6: F and M in closed form) at 8, 16, 32 elements per diameter, for the
    paper's scheme, the default and the default with mu_r sampled; at 16, the paper scheme's
    collocation density, cut-cell quadrature and ring placement, each part of the default alone,
    and the filled particle's retraction.
(b) The wire case (cases/wire-single.toml) on M1-M6 against the boundary-fitted reference
    (n = 128), whose F and M come from the same two runs there, for the three schemes.
(c) The same particle off the centre line, where it turns: M1-M6 against the default's M10.
Writes verify/accuracy/{results.md,errors.csv}."""
import math
import os
import re
import sys

sys.path.insert(0, os.path.dirname(__file__))
from common import (DEFAULT_SCHEME, PAPER_SCHEME, ROOT, load_average, markdown_table, replace_keys,
                    run_case, with_scheme, write_csv)

OUT = os.path.join(ROOT, "verify", "accuracy")
REGULAR = open(os.path.join(ROOT, "cases", "wire-single.toml")).read()
FITTED = open(os.path.join(ROOT, "cases", "wire-single-fitted.toml")).read()
MESHES = {"M1": 34, "M2": 68, "M3": 102, "M4": 136, "M5": 170, "M6": 204}

# The two schemes (common.py) under this script's short names.
PAPER, NEW = PAPER_SCHEME, DEFAULT_SCHEME
# The default with the paper's sampled mu_r: what the smoothing adds.
SAMPLED = (NEW[0], PAPER[1])
SCHEMES = {"paper": PAPER, "default, μ_r sampled": SAMPLED, "default": NEW}
# Each part of the default scheme on its own, on top of the paper's.
PARTS = {
    "paper": PAPER,
    "+ filled particle, retracted 0.074 h": ('constraint = "area"\nmagnetic_load = "volume"\n', PAPER[1]),
    "+ rigid magnetic load": ('constraint = "ring"\nmagnetic_load = "rigid"\n', PAPER[1]),
    "+ smoothed permeability": (PAPER[0], NEW[1]),
    "default (all three)": NEW,
}


def benchmark(n, scheme=PAPER, driven=False, mesh_extra="", stokes_extra=""):
    """The exact benchmark's case text on an n-cell O-grid; `driven`: no field, unit force and
    torque on a non-magnetic disk (the mobility problem)."""
    field = ('kind = "uniform"\nb0 = [0.0, 0.0]' if driven else
             'kind = "wire"\nposition = [6.0, 0.0]\ncurrent = 1.0\nimages = true')
    load = 'mu_r = 1.0\nforce = [1.0, 0.0]\ntorque = 1.0' if driven else "mu_r = 2.0"
    text = (f'[domain]\nkind = "circle"\ncenter = [0.0, 0.0]\nradius = 4.0\n[mesh]\nn = {n}\n'
            f'{mesh_extra}[field]\n{field}\n[[particles]]\ncenter = [0.0, 0.0]\nradius = 1.0\n{load}\n')
    return with_scheme(text, scheme, stokes_extra)


def exact():
    """F, the translational and rotational mobility of the benchmark (R = 4, a = 1, eta = 1)."""
    r, a, d, beta = 4.0, 1.0, 6.0, 1.0 / 3.0
    force = beta * a * a / (2 * math.pi * d * (d * d - a * a))
    mobility = (math.log(r / a) - (r * r - a * a) / (r * r + a * a)) / (4 * math.pi)
    rotation = (r * r - a * a) / (4 * math.pi * a * a * r * r)
    return force, mobility, rotation


def radius_shift(ef_m, ef_w, h):
    """The radius change, in element lengths h, that would explain the mobility errors of the
    benchmark's disk (a = 1, R = 4): e_M = (a/M) dM/da da, e_W = (a/W) dW/da da."""
    r, a = 4.0, 1.0
    m = math.log(r / a) - (r * r - a * a) / (r * r + a * a)
    dm = -1.0 / a + 4.0 * a * r * r / (r * r + a * a) ** 2
    dw = -2.0 * a / (r * r - a * a) - 2.0 / a
    return ef_m * m / dm / h, ef_w / dw / h


def split(coupled, driven, ref):
    """Relative errors of F, M (and rotation), U, and U's error predicted from F's and M's."""
    f, u = coupled["magnetic_force"][0], coupled["velocity"][0]
    m, w = driven["velocity"][0] / driven["force"], driven["velocity"][2] / driven["torque"]
    ef, em, eu = f / ref["F"] - 1, m / ref["M"] - 1, u / ref["U"] - 1
    ew = w / ref["W"] - 1 if ref.get("W") else float("nan")
    return ef, em, ew, eu, (1 + ef) * (1 + em) - 1


def particle(info, force=1.0, torque=1.0):
    p = info["particles"][0]
    return {"magnetic_force": p["magnetic_force"], "velocity": p["velocity"], "force": force,
            "torque": torque, "deviation": info["diagnostics"]["interior_deviation"][0]}


def fmt(e):
    return f"{100 * e:+.3f} %"


def pair(text, dtext, name):
    """The coupled and the driven run of one configuration."""
    return particle(run_case(text, name=name)[0]), particle(run_case(dtext, name=name + "d")[0])


def exact_ref():
    force, mobility, rotation = exact()
    return {"F": force, "M": mobility, "W": rotation, "U": force * mobility}


def exact_levels(report, csv_rows):
    ref = exact_ref()
    head = ["scheme", "elements per diameter", "F error", "M error", "rotation error", "U error",
            "U error from F and M", "interior deviation", "radius shift from M / from rotation [h]"]
    rows = []
    for scheme, keys in SCHEMES.items():
        for n in (32, 64, 128):
            c, d = pair(benchmark(n, keys), benchmark(n, keys, True), f"ex{n}")
            ef, em, ew, eu, pred = split(c, d, ref)
            sm, sw = radius_shift(em, ew, 8.0 / n)
            rows.append([scheme, n // 4, fmt(ef), fmt(em), fmt(ew), fmt(eu), fmt(pred),
                         f"{100 * c['deviation']:.2f} %", f"{sm:+.3f} / {sw:+.3f}"])
            csv_rows.append(["exact", n // 4, "scheme", scheme, ef, em, ew, eu])
    report += ["## Exact coupled benchmark\n",
               "Errors against the closed forms (F from the wire's images, M and the rotation "
               "rate of a disk in a concentric cavity). The interior deviation is the largest "
               "relative deviation from rigid motion at the nodes within a/2 of the centre.\n",
               markdown_table(head, rows), ""]


def exact_sweeps(report, csv_rows):
    """At 16 elements per diameter: the paper scheme's knobs, the default scheme's parts, and the
    filled particle's retraction."""
    ref = exact_ref()
    sweeps = [
        ("stokes.collocation_density", [1.0, 2.0, 3.0, 4.0],
         lambda v: dict(scheme=PAPER, stokes_extra=f"collocation_density = {v}\n")),
        ("mesh.cut_subdivisions", [1, 2, 4, 8],
         lambda v: dict(scheme=PAPER, mesh_extra=f"cut_subdivisions = {v}\n")),
        ("stokes.ring_shift", [0.0, 0.025, 0.05, 0.1],
         lambda v: dict(scheme=PAPER, stokes_extra=f"ring_shift = {v}\n")),
        ("scheme", list(PARTS), lambda v: dict(scheme=PARTS[v])),
        ("stokes.ring_shift (filled particle)", [0.0, 0.05, 0.07, 0.074, 0.078, 0.1],
         lambda v: dict(scheme=NEW, stokes_extra=f"ring_shift = {v}\n")),
    ]
    for key, values, keys in sweeps:
        rows = []
        for v in values:
            c, d = pair(benchmark(64, **keys(v)), benchmark(64, driven=True, **keys(v)), "sw")
            ef, em, ew, eu, _ = split(c, d, ref)
            rows.append([v, fmt(ef), fmt(em), fmt(ew), fmt(eu), f"{100 * c['deviation']:.2f} %"])
            csv_rows.append(["exact", 16, key, v, ef, em, ew, eu])
        report += [f"### `{key}` at 16 elements per diameter\n",
                   markdown_table([key, "F error", "M error", "rotation error", "U error",
                                   "interior deviation"], rows), ""]


def driven_wire(text):
    """The wire case's particle with no field and a unit force: its mobility problem."""
    text = re.sub(r"\[field\]\n(?:[^\[\n][^\n]*\n|\n)*", '[field]\nkind = "uniform"\nb0 = [0.0, 0.0]\n\n', text)
    return text.replace("mu_r = 2.0", "mu_r = 1.0\nforce = [1.0, 0.0]\ntorque = 1.0")


def slope(hs, errors):
    """Least-squares slope of log|e| against log h."""
    xs, ys = [math.log(h) for h in hs], [math.log(abs(e)) for e in errors]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)


def wire_part(report, csv_rows):
    fit, fitd = pair(replace_keys(FITTED, n=128), replace_keys(driven_wire(FITTED), n=128), "fit")
    ref = {"F": fit["magnetic_force"][0], "M": fitd["velocity"][0], "W": fitd["velocity"][2],
           "U": fit["velocity"][0]}
    head = ["mesh", "elements per diameter", "F error", "M error", "rotation error", "U error",
            "U error from F and M", "interior deviation"]
    report += ["## Wire case (paper §4) against the fitted reference (n = 128)\n",
               f"Fitted reference: F = {ref['F']:.9e}, M = {ref['M']:.9e}, U = {ref['U']:.9e}.\n"]
    for scheme, keys in SCHEMES.items():
        rows, hs, errs = [], [], {"F": [], "M": [], "U": []}
        for name, m in MESHES.items():
            text = replace_keys(with_scheme(REGULAR, keys), nx=m, ny=m)
            c, d = pair(text, driven_wire(text), name)
            ef, em, ew, eu, pred = split(c, d, ref)
            per_d = 4.0 * m / 20.0
            hs.append(20.0 / m)
            for k, e in (("F", ef), ("M", em), ("U", eu)):
                errs[k].append(e)
            rows.append([name, f"{per_d:.1f}", fmt(ef), fmt(em), fmt(ew), fmt(eu), fmt(pred),
                         f"{100 * c['deviation']:.2f} %"])
            csv_rows.append(["wire", per_d, "scheme", scheme, ef, em, ew, eu])
        orders = ", ".join(f"{k} {slope(hs, e):.2f}" for k, e in errs.items())
        report += [f"### {scheme} scheme\n", markdown_table(head, rows), "",
                   f"Least-squares order of |error| over M1-M6: {orders}.\n"]


def off_centre(report, csv_rows):
    """The wire case's particle moved off the centre line, where the cavity makes it turn: no
    closed form and no fitted mesh (that one is built around the centre), so each scheme's
    M1-M6 against the default on M10."""
    text = REGULAR.replace("center = [0.0, 0.0]", "center = [3.3, 4.1]")
    runs = [("default", m) for m in ("M1", "M2", "M3", "M4", "M6")] + [("paper", "M3"), ("paper", "M10")]
    meshes = dict(MESHES, M10=340)
    ref = None
    rows = []
    for scheme, mesh in [("default", "M10")] + runs:
        keys = NEW if scheme == "default" else PAPER
        case = replace_keys(with_scheme(text, keys), nx=meshes[mesh], ny=meshes[mesh])
        u = run_case(case, name=f"off{scheme}{mesh}")[0]["particles"][0]["velocity"]
        if ref is None:
            ref = u
            continue
        e = [u[k] / ref[k] - 1 for k in range(3)]
        rows.append([scheme, mesh, fmt(e[0]), fmt(e[1]), fmt(e[2])])
        csv_rows.append(["off-centre", 4.0 * meshes[mesh] / 20.0, "scheme", scheme, "", "", e[2], e[0]])
    report += ["## An off-centre particle (self-convergence)\n",
               "The wire case's particle at (3.3, 4.1), where the cavity turns it "
               f"(default on M10: U = ({ref[0]:.6e}, {ref[1]:.6e}), ω = {ref[2]:.6e}); "
               "errors against the default on M10 (340², 68 elements per diameter).\n",
               markdown_table(["scheme", "mesh", "U_x error", "U_y error", "ω error"], rows), ""]


def main():
    os.makedirs(OUT, exist_ok=True)
    report = ["# Fixed-mesh accuracy: the error of U split into force and mobility\n",
              f"`scripts/verify-accuracy`; 2 ranks, load average at start {load_average()}. For one "
              "particle U = M F, so 1 + e_U = (1 + e_F)(1 + e_M): the column 'U error from F "
              "and M' checks the split. `paper`: `stokes.constraint = \"ring\"`, "
              "`stokes.magnetic_load = \"volume\"`, `mesh.permeability = \"sampled\"`; "
              "`default`: `constraint = \"area\"` (a filled particle, retracted 0.074 h, its force spread over the disk), "
              "`magnetic_load = \"rigid\"` and `mesh.permeability = \"smoothed\"`; "
              "`default, μ_r sampled`: the default with the paper's `permeability = "
              "\"sampled\"` (docs/method.md, \"Fixed-mesh accuracy\").\n"]
    csv_rows = []
    exact_levels(report, csv_rows)
    exact_sweeps(report, csv_rows)
    wire_part(report, csv_rows)
    off_centre(report, csv_rows)
    write_csv(os.path.join(OUT, "errors.csv"),
              ["scene", "elements_per_diameter", "sweep", "value", "e_F", "e_M", "e_rotation", "e_U"],
              csv_rows)
    with open(os.path.join(OUT, "results.md"), "w") as f:
        f.write("\n".join(report))
    print("\n".join(report))


if __name__ == "__main__":
    main()
