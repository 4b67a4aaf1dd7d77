"""The peer: the same Q2 Poisson and Q2/Q1 Stokes problems in DOLFINx 0.5 (Debian's
python3-dolfinx-real, on the same PETSc 3.18 / hypre / MUMPS / OpenMPI as magsim).

    mpirun -n R python3 scripts/lib/peer_dolfinx.py poisson N   -> JSON {dofs, assembly_s, solve_s, iterations}
    mpirun -n R python3 scripts/lib/peer_dolfinx.py stokes N    -> JSON {dofs, assembly_s, solve_s}

Poisson (the magnetostatic problem of magsim): unit square, N x N Q2 quadrilaterals,
-div(k grad A) = 0 with k = 1/2 in the disk r < 0.1 about the centre (a DG0 coefficient, set
by cell midpoints) and 1 outside, A = y on the boundary, CG + BoomerAMG, rtol 1e-10.
Stokes: Taylor-Hood Q2/Q1 on the same mesh, lid-driven cavity, one pressure pinned, MUMPS LU.
Form compilation (JIT) is done before the clocks start; times are max over ranks.
"""
import json
import sys
import time

import numpy as np
import ufl
from dolfinx import fem, mesh
from dolfinx.fem.petsc import apply_lifting, assemble_matrix, assemble_vector, set_bc
from mpi4py import MPI
from petsc4py import PETSc

COMM = MPI.COMM_WORLD


def clock():
    COMM.Barrier()
    return time.perf_counter()


def square(n):
    return mesh.create_unit_square(COMM, n, n, cell_type=mesh.CellType.quadrilateral)


def boundary_dofs(space, msh):
    msh.topology.create_connectivity(1, 2)
    facets = mesh.exterior_facet_indices(msh.topology)
    return fem.locate_dofs_topological(space, 1, facets)


def assemble(a, L, bcs):
    A = assemble_matrix(a, bcs=bcs)
    A.assemble()
    b = assemble_vector(L)
    apply_lifting(b, [a], [bcs])
    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    set_bc(b, bcs)
    return A, b


def poisson(n):
    msh = square(n)
    V = fem.FunctionSpace(msh, ("Lagrange", 2))
    kappa = fem.Function(fem.FunctionSpace(msh, ("DG", 0)))
    kappa.interpolate(lambda x: np.where((x[0] - 0.5) ** 2 + (x[1] - 0.5) ** 2 < 0.01, 0.5, 1.0))
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    a = fem.form(kappa * ufl.inner(ufl.grad(u), ufl.grad(v)) * ufl.dx)
    L = fem.form(fem.Constant(msh, PETSc.ScalarType(0.0)) * v * ufl.dx)
    g = fem.Function(V)
    g.interpolate(lambda x: x[1])
    bc = fem.dirichletbc(g, boundary_dofs(V, msh))
    t0 = clock()
    A, b = assemble(a, L, [bc])
    t1 = clock()
    ksp = PETSc.KSP().create(COMM)
    ksp.setOperators(A)
    ksp.setType("cg")
    ksp.getPC().setType("hypre")
    ksp.getPC().setHYPREType("boomeramg")
    ksp.setTolerances(rtol=1e-10)
    x = A.createVecRight()
    ksp.solve(b, x)
    t2 = clock()
    assert ksp.getConvergedReason() > 0
    return {"dofs": V.dofmap.index_map.size_global, "assembly_s": t1 - t0, "solve_s": t2 - t1,
            "iterations": ksp.getIterationNumber()}


def stokes(n):
    msh = square(n)
    P2 = ufl.VectorElement("Lagrange", msh.ufl_cell(), 2)
    P1 = ufl.FiniteElement("Lagrange", msh.ufl_cell(), 1)
    W = fem.FunctionSpace(msh, P2 * P1)
    (u, p), (v, q) = ufl.TrialFunctions(W), ufl.TestFunctions(W)
    a = fem.form((ufl.inner(ufl.grad(u), ufl.grad(v)) - p * ufl.div(v) - q * ufl.div(u)) * ufl.dx)
    zero = fem.Constant(msh, PETSc.ScalarType((0.0, 0.0)))
    L = fem.form(ufl.inner(zero, v) * ufl.dx)
    V, _ = W.sub(0).collapse()
    lid = fem.Function(V)
    lid.interpolate(lambda x: np.vstack((np.where(x[1] > 1 - 1e-12, 1.0, 0.0), 0.0 * x[0])))
    msh.topology.create_connectivity(1, 2)
    facets = mesh.exterior_facet_indices(msh.topology)
    dofs = fem.locate_dofs_topological((W.sub(0), V), 1, facets)
    Q, _ = W.sub(1).collapse()
    corner = fem.locate_dofs_geometrical((W.sub(1), Q), lambda x: np.isclose(x[0], 0) & np.isclose(x[1], 0))
    p0 = fem.Function(Q)
    bcs = [fem.dirichletbc(lid, dofs, W.sub(0)), fem.dirichletbc(p0, corner, W.sub(1))]
    t0 = clock()
    A, b = assemble(a, L, bcs)
    t1 = clock()
    ksp = PETSc.KSP().create(COMM)
    ksp.setOperators(A)
    ksp.setType("preonly")
    ksp.getPC().setType("lu")
    ksp.getPC().setFactorSolverType("mumps")
    x = A.createVecRight()
    ksp.solve(b, x)
    t2 = clock()
    dofs_total = sum(W.sub(i).collapse()[0].dofmap.index_map.size_global * W.sub(i).collapse()[0].dofmap.index_map_bs for i in range(2))
    return {"dofs": dofs_total, "assembly_s": t1 - t0, "solve_s": t2 - t1}


if __name__ == "__main__":
    problem, n = sys.argv[1], int(sys.argv[2])
    result = {"poisson": poisson, "stokes": stokes}[problem](n)
    result = {k: (COMM.allreduce(v, op=MPI.MAX) if isinstance(v, float) else v) for k, v in result.items()}
    if COMM.rank == 0:
        print(json.dumps(result))
