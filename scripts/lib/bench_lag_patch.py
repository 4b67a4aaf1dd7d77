"""Would a lagged factorisation plus a local patch solve beat a fresh factorisation per step?

The monolithic Stokes path refactorises the coupled matrix at every step of the rotating chain,
because FGMRES preconditioned by an earlier step's factorisation alone stalls once the
collocation points have drifted more than a few hundredths of a cell (`src/stokes/lag.rs`).
This study takes two consecutive steps' matrices of a case (dumped by magsim on 1 rank), and
preconditions the later one by

- the earlier factorisation alone (what `-stokes_lag_max_drift` now skips),
- that factorisation, then an exact solve of the later matrix restricted to the unknowns within
  `depth` graph steps of the particle rows (multiplicative: lag then patch), and
- patch, lag, patch (the symmetric multiplicative form),

and reports FGMRES iterations to rtol 1e-12 with the timings of each ingredient on 1 rank, and
the cost per step each would have against a fresh numeric factorisation plus one solve. Runs under
Debian's python3 with petsc4py (installed here if missing); writes bench/lag-patch.{csv,md}.
"""
import json
import os
import re
import subprocess
import sys
import time

import numpy as np
import petsc4py

petsc4py.init(sys.argv[:1])
from petsc4py import PETSc  # noqa: E402
import scipy.sparse as sp  # noqa: E402

sys.path.insert(0, os.path.dirname(__file__))
from common import BINARY, ENV, MPIRUN, ROOT, git_commit, load_average, markdown_table, write_csv  # noqa: E402

WORK = os.path.join(ROOT, "out", "bench-lag-patch")
CASE = os.path.join(ROOT, "cases", "chain-ma0.002.toml")
STEPS = (1, 40)
DEPTHS = (2, 4, 8)
RTOL = 1e-12
MUMPS = {"mat_mumps_icntl_6": 0, "mat_mumps_icntl_12": 1, "mat_mumps_icntl_14": 100}


def dump(steps):
    """(matrix, rhs, fluid rows, drift/h) of the last solve of a run of `steps` steps."""
    out = os.path.join(WORK, f"s{steps}")
    os.makedirs(out, exist_ok=True)
    mat, rhs = os.path.join(out, "A.bin"), os.path.join(out, "b.bin")
    for f in (mat, rhs):
        if os.path.exists(f):
            os.remove(f)
    env = dict(ENV, RUST_LOG="magsim::stokes::coupled=debug")
    cmd = MPIRUN + ["-n", "1", BINARY, CASE, "--output", out, "--force", "--steps", str(steps), "--",
                    "-stokes_lag_max_drift", "0", "-stokes_ksp_view_mat", f"binary:{mat}",
                    "-stokes_ksp_view_rhs", f"binary:{rhs}"]
    log = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stderr
    drifts = re.findall(r"coupled solve .*drift=([0-9.e+-]+|inf)", log)
    fluid = json.load(open(os.path.join(out, "run.json")))["dofs"]["stokes"]
    return last(mat, PETSc.Mat), last(rhs, PETSc.Vec), fluid, float(drifts[-1]) if drifts else None


def last(path, kind):
    """The last object of a PETSc binary file (a run appends one per solve)."""
    viewer = PETSc.Viewer().createBinary(path, "r")
    obj = None
    while True:
        nxt = kind()
        try:
            nxt.load(viewer)
        except PETSc.Error:
            return obj
        obj = nxt


def factor(m, prefix):
    """A MUMPS LDLᵀ solver of `m`, the time its set-up took (analysis and numeric
    factorisation) and the time of a numeric factorisation alone (a repeat on the same
    pattern, as magsim's fixed-pattern steps do)."""
    opts = PETSc.Options()
    for k, v in MUMPS.items():
        opts[prefix + k] = v
    ksp = PETSc.KSP().create()
    ksp.setOperators(m)
    ksp.setType("preonly")
    ksp.getPC().setType("cholesky")
    ksp.getPC().setFactorSolverType("mumps")
    ksp.setOptionsPrefix(prefix)
    ksp.setFromOptions()
    start = time.perf_counter()
    ksp.setUp()
    setup = time.perf_counter() - start
    # The same values written again: a new matrix state in the same pattern, and the
    # operators set again (a set-up KSP skips PCSetUp), so the next set-up is a numeric
    # factorisation only.
    m.setValue(0, 0, m.getValue(0, 0))
    m.assemble()
    ksp.setOperators(m)
    start = time.perf_counter()
    ksp.setUp()
    return ksp, setup, time.perf_counter() - start


def timed(f, repeat=5):
    start = time.perf_counter()
    for _ in range(repeat):
        f()
    return (time.perf_counter() - start) / repeat


def patch_rows(m, fluid, depth):
    """The unknowns within `depth` graph steps of the particle rows (rows >= fluid)."""
    n = m.getSize()[0]
    ip, jp, _ = m.getValuesCSR()
    graph = sp.csr_matrix((np.ones(len(jp)), jp, ip), shape=(n, n))
    inside = np.zeros(n, bool)
    inside[fluid:] = True
    front = inside.copy()
    for _ in range(depth):
        reached = np.zeros(n, bool)
        reached[graph[np.flatnonzero(front)].indices] = True
        front = reached & ~inside
        inside |= reached
    return np.flatnonzero(inside).astype(PETSc.IntType)


class Preconditioner:
    """Lagged global solve, optionally combined with a patch solve of the current matrix."""

    def __init__(self, matrix, lagged, patch=None, symmetric=False):
        self.a, self.lagged, self.sym = matrix, lagged, symmetric
        self.t, self.r = matrix.createVecs()
        if patch is not None:
            self.rows, self.patch = patch
            self.rp = PETSc.Vec().createSeq(len(self.rows))
            self.yp = self.rp.duplicate()
        else:
            self.patch = None

    def add_patch(self, r, y):
        self.rp.setArray(r.getArray()[self.rows])
        self.patch.solve(self.rp, self.yp)
        a = y.getArray()
        a[self.rows] += self.yp.getArray()
        y.setArray(a)

    def residual(self, x, y):
        self.a.mult(y, self.t)
        x.copy(self.r)
        self.r.axpy(-1.0, self.t)
        return self.r

    def apply(self, pc, x, y):
        y.set(0.0)
        if self.patch is not None and self.sym:
            self.add_patch(x, y)
            self.lagged.solve(self.residual(x, y), self.t)
            y.axpy(1.0, self.t)
        else:
            self.lagged.solve(x, y)
        if self.patch is not None:
            self.add_patch(self.residual(x, y), y)


def iterations(matrix, rhs, pc_object):
    ksp = PETSc.KSP().create()
    ksp.setOperators(matrix)
    ksp.setType("fgmres")
    ksp.setGMRESRestart(60)
    ksp.setTolerances(rtol=RTOL, atol=1e-50, max_it=40)
    ksp.getPC().setType("python")
    ksp.getPC().setPythonContext(pc_object)
    x = rhs.duplicate()
    ksp.solve(rhs, x)
    return ksp.getIterationNumber(), ksp.getConvergedReason() > 0


def study(steps):
    a0, _, _, _ = dump(steps - 1)
    a1, b1, fluid, drift = dump(steps)
    lagged, _, t_factor = factor(a0, "lag_")
    x = b1.duplicate()
    t_solve = timed(lambda: lagged.solve(b1, x))
    t_mult = timed(lambda: a1.mult(b1, x))
    fresh = t_factor + t_solve
    rows = []
    its, ok = iterations(a1, b1, Preconditioner(a1, lagged))
    rows.append((steps, drift, "lag only", "—", its, ok, t_factor, t_solve, "", "",
                 its * (t_solve + t_mult), fresh))
    for depth in DEPTHS:
        p = patch_rows(a1, fluid, depth)
        iset = PETSc.IS().createGeneral(p)
        sub = a1.createSubMatrix(iset, iset)
        # The patch moves with the particles: every step analyses it anew.
        patch, t_pf, _ = factor(sub, f"patch{depth}_")
        xp = PETSc.Vec().createSeq(len(p))
        bp = xp.duplicate()
        bp.setArray(b1.getArray()[p])
        t_ps = timed(lambda: patch.solve(bp, xp))
        for sym, label in ((False, "lag, patch"), (True, "patch, lag, patch")):
            its, ok = iterations(a1, b1, Preconditioner(a1, lagged, (p, patch), sym))
            per_it = t_solve + (2 if sym else 1) * (t_ps + t_mult)
            rows.append((steps, drift, label, len(p), its, ok, t_factor, t_solve, t_pf, t_ps,
                         t_pf + its * per_it, fresh))
    return rows


def main():
    os.makedirs(WORK, exist_ok=True)
    os.makedirs(os.path.join(ROOT, "bench"), exist_ok=True)
    commit = git_commit()
    load = load_average()
    header = ["step", "drift [h]", "preconditioner", "patch unknowns", "FGMRES its", "converged",
              "global numeric factor [s]", "global solve [s]", "patch factor [s]", "patch solve [s]",
              "est. step [s]", "fresh step [s]"]
    rows = [r for s in STEPS for r in study(s)]
    fmt = [[f"{v:.3g}" if isinstance(v, float) else str(v) for v in r] for r in rows]
    text = (f"bench-lag-patch, commit {commit}, `{os.path.relpath(CASE, ROOT)}`, 1 rank, "
            f"load average {load}\n\n{markdown_table(header, fmt)}\n")
    print(text)
    open(os.path.join(ROOT, "bench", "lag-patch.md"), "w").write(text)
    write_csv(os.path.join(ROOT, "bench", "lag-patch.csv"), header, rows)


if __name__ == "__main__":
    main()
