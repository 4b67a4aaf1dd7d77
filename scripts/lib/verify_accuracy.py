"""Where the fixed-mesh particle velocity loses its accuracy (scripts/verify-accuracy): the
error of U split into the error of the magnetic force F and the error of the mobility M (the
drag of a disk driven by a prescribed force, no field), since U = M F for one particle.

(a) The exact coupled benchmark (circular cavity R = 4, disk a = 1, mu_r = 2, a wire with its
    images at d = 6: F and M in closed form) at 8, 16, 32 elements per diameter; then, at 16,
    the collocation density, the cut-cell quadrature and the ring's placement.
(b) The wire case (cases/wire-single.toml) on M1-M6 against the boundary-fitted reference
    (n = 128), whose F and M come from the same two runs there.
Writes verify/accuracy/{results.md,*.csv}."""
import math
import os
import re
import sys

sys.path.insert(0, os.path.dirname(__file__))
from common import ROOT, load_average, markdown_table, replace_keys, run_case, write_csv

OUT = os.path.join(ROOT, "verify", "accuracy")
REGULAR = open(os.path.join(ROOT, "cases", "wire-single.toml")).read()
FITTED = open(os.path.join(ROOT, "cases", "wire-single-fitted.toml")).read()
MESHES = {"M1": 34, "M2": 68, "M3": 102, "M4": 136, "M5": 170, "M6": 204}
# The radius shift the exact benchmark's translational mobility asks for (about 0.03 h), tried
# on the wire case, which it was not read from.
WIRE_SHIFT = 0.03


def benchmark(n, extra="", driven=False):
    """The exact benchmark's case text on an n-cell O-grid; `driven`: no field, unit force and
    torque on a non-magnetic disk (the mobility problem)."""
    field = ('kind = "uniform"\nb0 = [0.0, 0.0]' if driven else
             'kind = "wire"\nposition = [6.0, 0.0]\ncurrent = 1.0\nimages = true')
    load = 'mu_r = 1.0\nforce = [1.0, 0.0]\ntorque = 1.0' if driven else "mu_r = 2.0"
    return (f'[domain]\nkind = "circle"\ncenter = [0.0, 0.0]\nradius = 4.0\n[mesh]\nn = {n}\n'
            f'[field]\n{field}\n[[particles]]\ncenter = [0.0, 0.0]\nradius = 1.0\n{load}\n{extra}')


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
            "torque": torque}


def fmt(e):
    return f"{100 * e:+.3f} %"


def exact_part(report, csv_rows):
    force, mobility, rotation = exact()
    ref = {"F": force, "M": mobility, "W": rotation, "U": force * mobility}
    head = ["elements per diameter", "F error", "M error", "rotation error", "U error",
            "U error from F and M", "radius shift from M / from rotation [h]"]
    rows = []
    for n in (32, 64, 128):
        c = particle(run_case(benchmark(n), name=f"ex{n}")[0])
        d = particle(run_case(benchmark(n, driven=True), name=f"exd{n}")[0])
        ef, em, ew, eu, pred = split(c, d, ref)
        sm, sw = radius_shift(em, ew, 8.0 / n)
        rows.append([n // 4, fmt(ef), fmt(em), fmt(ew), fmt(eu), fmt(pred), f"{sm:+.3f} / {sw:+.3f}"])
        csv_rows.append(["exact", n // 4, "", "", ef, em, ew, eu])
    report += ["## Exact coupled benchmark\n",
               "Errors against the closed forms (F from the wire's images, M and the rotation "
               "rate of a disk in a concentric cavity).\n", markdown_table(head, rows), ""]
    sweeps = [("stokes.collocation_density", [1.0, 2.0, 3.0, 4.0], "[stokes]\ncollocation_density = {}\n"),
              ("mesh.cut_subdivisions", [1, 2, 4, 8], ""),
              ("stokes.ring_shift", [0.0, 0.025, 0.05, 0.1], "[stokes]\nring_shift = {}\n")]
    for key, values, extra in sweeps:
        rows = []
        for v in values:
            if key.startswith("mesh"):
                text = benchmark(64).replace("n = 64\n", f"n = 64\ncut_subdivisions = {v}\n")
                dtext = benchmark(64, driven=True).replace("n = 64\n", f"n = 64\ncut_subdivisions = {v}\n")
            else:
                text, dtext = benchmark(64, extra.format(v)), benchmark(64, extra.format(v), True)
            c = particle(run_case(text, name=f"sw{v}")[0])
            d = particle(run_case(dtext, name=f"swd{v}")[0])
            ef, em, ew, eu, _ = split(c, d, ref)
            rows.append([v, fmt(ef), fmt(em), fmt(ew), fmt(eu)])
            csv_rows.append(["exact", 16, key, v, ef, em, ew, eu])
        report += [f"### `{key}` at 16 elements per diameter\n",
                   markdown_table([key, "F error", "M error", "rotation error", "U error"], rows), ""]


def driven_wire(text):
    """The wire case's particle with no field and a unit force: its mobility problem."""
    text = re.sub(r"\[field\]\n(?:[^\[\n][^\n]*\n|\n)*", '[field]\nkind = "uniform"\nb0 = [0.0, 0.0]\n\n', text)
    return text.replace("mu_r = 2.0", "mu_r = 1.0\nforce = [1.0, 0.0]\ntorque = 1.0")


def wire_part(report, csv_rows):
    fit = particle(run_case(replace_keys(FITTED, n=128), name="fit")[0])
    fitd = particle(run_case(replace_keys(driven_wire(FITTED), n=128), name="fitd")[0])
    ref = {"F": fit["magnetic_force"][0], "M": fitd["velocity"][0], "W": fitd["velocity"][2],
           "U": fit["velocity"][0]}
    head = ["mesh", "elements per diameter", "F error", "M error", "rotation error", "U error",
            "U error from F and M"]
    report += ["## Wire case (paper §4) against the fitted reference (n = 128)\n",
               f"Fitted reference: F = {ref['F']:.9e}, M = {ref['M']:.9e}, U = {ref['U']:.9e}.\n"]
    for shift in (0.0, WIRE_SHIFT):
        rows = []
        for name, m in MESHES.items():
            text = REGULAR.replace("[stokes]\n", f"[stokes]\nring_shift = {shift}\n")
            dtext = driven_wire(text)
            c = particle(run_case(replace_keys(text, nx=m, ny=m), name=name)[0])
            d = particle(run_case(replace_keys(dtext, nx=m, ny=m), name=name + "d")[0])
            ef, em, ew, eu, pred = split(c, d, ref)
            per_d = 4.0 * m / 20.0
            rows.append([name, f"{per_d:.1f}", fmt(ef), fmt(em), fmt(ew), fmt(eu), fmt(pred)])
            csv_rows.append(["wire", per_d, "stokes.ring_shift", shift, ef, em, ew, eu])
        report += [f"### `stokes.ring_shift = {shift}`\n", markdown_table(head, rows), ""]


def main():
    os.makedirs(OUT, exist_ok=True)
    report = ["# Fixed-mesh accuracy: the error of U split into force and mobility\n",
              f"`scripts/verify-accuracy`; 2 ranks, load average at start {load_average()}. For one "
              "particle U = M F, so 1 + e_U = (1 + e_F)(1 + e_M): the last column checks the split.\n"]
    csv_rows = []
    exact_part(report, csv_rows)
    wire_part(report, csv_rows)
    write_csv(os.path.join(OUT, "errors.csv"),
              ["scene", "elements_per_diameter", "sweep", "value", "e_F", "e_M", "e_rotation", "e_U"],
              csv_rows)
    with open(os.path.join(OUT, "results.md"), "w") as f:
        f.write("\n".join(report))
    print("\n".join(report))


if __name__ == "__main__":
    main()
