//! Preconditioner for the Schur complement of the iterative Stokes path. With the fields
//! "u" (velocity) and "c" (pressure + rigid-ring unknowns), PCFIELDSPLIT's Schur complement is
//! S = D - [B; C] A⁻¹ [Bᵀ Cᵀ] on "c". Its pressure block is spectrally the pressure mass
//! matrix -M_p/η (the standard Stokes result); its multiplier block is approximated by
//! -C diag(A)⁻¹ Cᵀ, kept together with the exact rigid-body coupling -G. This module assembles
//! that matrix, S_p, in the "c" numbering (this rank's pressures, then on the last rank the
//! ring unknowns).
use super::dofs::StokesDofs;
use crate::fem::geometry::for_each_point;
use crate::fem::stokes::{StokesElement, NP};
use crate::mesh::{numbering::Distribution, Mesh};
use crate::particles::rigid_ring::RingPoint;
use crate::petsc::{Matrix, Petsc, Result};
use std::collections::HashMap;

/// Numbering of the "c" field.
#[derive(Debug, Clone)]
pub struct SchurLayout {
    /// First "c" index of each rank, length size + 1.
    offsets: Vec<usize>,
    /// First pressure (coupled numbering) of each rank.
    p_first: Vec<usize>,
}

impl SchurLayout {
    /// Layout for `dofs`.
    pub fn new(dofs: &StokesDofs) -> Self {
        Self::build(dofs, true)
    }

    /// The pressures alone (the "p" field of the fluid operator K = [A Bᵀ; B 0]).
    pub fn pressures(dofs: &StokesDofs) -> Self {
        Self::build(dofs, false)
    }

    fn build(dofs: &StokesDofs, ring: bool) -> Self {
        let mut offsets = vec![0usize; dofs.size + 1];
        let mut p_first = vec![0usize; dofs.size];
        for r in 0..dofs.size {
            p_first[r] = dofs.fluid_offsets[r] + 2 * dofs.owned_nodes[r];
            let mut n = dofs.fluid_offsets[r + 1] - p_first[r];
            if ring && r + 1 == dofs.size {
                n += dofs.particle_len();
            }
            offsets[r + 1] = offsets[r] + n;
        }
        SchurLayout { offsets, p_first }
    }

    /// "c" index of a pressure or ring unknown `g` of the coupled numbering.
    pub fn index(&self, dofs: &StokesDofs, g: i32) -> i32 {
        let g = g as usize;
        if g >= dofs.fluid_len() {
            let last = dofs.size - 1;
            let np_last = dofs.fluid_offsets[last + 1] - self.p_first[last];
            return (self.offsets[last] + np_last + g - dofs.fluid_len()) as i32;
        }
        let r = dofs.fluid_offsets.partition_point(|&s| s <= g) - 1;
        (self.offsets[r] + g - self.p_first[r]) as i32
    }

    /// Local size on `rank`.
    pub fn local_len(&self, rank: usize) -> usize {
        self.offsets[rank + 1] - self.offsets[rank]
    }
}

/// The scaled pressure mass matrix -M_p/η in the "c" layout (ring rows empty), once per run.
pub fn pressure_mass<'p>(
    petsc: &'p Petsc<'_>,
    mesh: &Mesh,
    dist: &Distribution,
    dofs: &StokesDofs,
    layout: &SchurLayout,
    eta: f64,
) -> Result<Matrix<'p>> {
    let local = layout.local_len(dofs.rank);
    let (lo, hi) = (layout.offsets[dofs.rank], layout.offsets[dofs.rank + 1]);
    // Pattern: pressures of the cells sharing a vertex (at most 9 for Q1, doubled at a split).
    let (ptr, cells) = mesh.node_cells();
    let mut rows: HashMap<i32, Vec<i32>> = HashMap::new();
    let r = dist.rank as usize;
    for &n in &dist.natural_of[dist.offsets[r]..dist.offsets[r + 1]] {
        for &c in &cells[ptr[n]..ptr[n + 1]] {
            let ps = dofs.cell_pressure(c, &mesh.cells[c]);
            for &g in ps
                .iter()
                .filter(|&&g| dofs.pres[n] == g || dofs.pres_inside[n] == g)
            {
                let cols = rows.entry(layout.index(dofs, g)).or_default();
                cols.extend(ps.iter().map(|&h| layout.index(dofs, h)));
            }
        }
    }
    let (mut d, mut o) = (vec![0i32; local], vec![0i32; local]);
    for (row, cols) in rows.iter_mut() {
        cols.sort_unstable();
        cols.dedup();
        let nd = cols
            .iter()
            .filter(|&&c| (lo..hi).contains(&(c as usize)))
            .count();
        d[*row as usize - lo] = nd as i32;
        o[*row as usize - lo] = (cols.len() - nd) as i32;
    }
    let m = Matrix::aij(petsc, local, &d, &o)?;
    for &c in &dist.my_cells {
        let cell = mesh.cells[c];
        let coords = cell.map(|n| mesh.nodes[n]);
        let mut e = StokesElement::zero();
        for_each_point(&coords, 1, |p| e.add_point(p, eta));
        let ps = dofs.cell_pressure(c, &cell);
        let idx = ps.map(|g| layout.index(dofs, g));
        let mut block = [[0.0; NP]; NP];
        for i in 0..NP {
            for j in 0..NP {
                // Pinned pressures keep their (positive) diagonal, as in the operator.
                block[i][j] = match (dofs.is_pinned(ps[i]), dofs.is_pinned(ps[j])) {
                    (false, false) => -e.mp[i][j],
                    _ if i == j => e.mp[i][i],
                    _ => 0.0,
                };
            }
        }
        m.add_block(&idx, &idx, block.as_flattened())?;
    }
    m.assemble()?;
    Ok(m)
}

/// S_p of one step: the cached pressure block plus the ring block on the last rank,
/// -C diag(A)⁻¹ Cᵀ between multipliers of points whose cells share nodes, and the exact -G,
/// -Gᵀ couplings to the rigid-body unknowns. `diag_a[2n + c]` is A's diagonal at node n,
/// component c (needed on the last rank only).
pub fn schur_preconditioner<'p>(
    petsc: &'p Petsc<'_>,
    mass: &Matrix<'p>,
    dofs: &StokesDofs,
    layout: &SchurLayout,
    mesh: &Mesh,
    points: &[RingPoint],
    diag_a: &[f64],
) -> Result<Matrix<'p>> {
    let local = layout.local_len(dofs.rank);
    let lo = layout.offsets[dofs.rank];
    let last = dofs.rank + 1 == dofs.size;
    let mut d = vec![0i32; local];
    let mut o = vec![0i32; local];
    mass.for_each_row(|row, cols, _| {
        let nd = cols
            .iter()
            .filter(|&&c| c as usize >= lo && (c as usize) < lo + local)
            .count();
        d[row - lo] = nd as i32;
        o[row - lo] = (cols.len() - nd) as i32;
    })?;
    let ring = if last {
        ring_entries(dofs, layout, mesh, points, diag_a)
    } else {
        Vec::new()
    };
    let mut per_row: HashMap<i32, usize> = HashMap::new();
    for (r, _, _) in &ring {
        *per_row.entry(*r).or_default() += 1;
    }
    for (r, n) in per_row {
        d[r as usize - lo] += n as i32;
    }
    let s = Matrix::aij(petsc, local, &d, &o)?;
    let mut copy = Ok(());
    mass.for_each_row(|row, cols, vals| {
        if copy.is_ok() {
            copy = s.add_block(&[row as i32], cols, vals);
        }
    })?;
    copy?;
    for (r, c, v) in ring {
        s.add_block(&[r], &[c], &[v])?;
    }
    s.assemble()?;
    Ok(s)
}

/// (row, column, value) of the ring block in the "c" numbering, each (row, column) once.
fn ring_entries(
    dofs: &StokesDofs,
    layout: &SchurLayout,
    mesh: &Mesh,
    points: &[RingPoint],
    diag_a: &[f64],
) -> Vec<(i32, i32, f64)> {
    let ci = |g: i32| layout.index(dofs, g);
    // Node → points whose cell contains it (the pairs C diag(A)⁻¹ Cᵀ couples).
    let mut at_node: HashMap<usize, Vec<(usize, f64)>> = HashMap::new();
    for (k, p) in points.iter().enumerate().filter(|(_, p)| p.active) {
        for (a, &n) in mesh.cells[p.cell].iter().enumerate() {
            if !dofs.wall[n] && p.n[a] != 0.0 {
                at_node.entry(n).or_default().push((k, p.n[a]));
            }
        }
    }
    let mut acc: HashMap<(i32, i32), f64> = HashMap::new();
    for (&n, list) in &at_node {
        for c in 0..2 {
            let inv = 1.0 / diag_a[2 * n + c];
            for &(k, nk) in list {
                for &(l, nl) in list {
                    let (pk, pl) = (&points[k], &points[l]);
                    let row = ci(dofs.multiplier(pk.particle, pk.k)[c]);
                    let col = ci(dofs.multiplier(pl.particle, pl.k)[c]);
                    *acc.entry((row, col)).or_default() -= nk * nl * inv;
                }
            }
        }
    }
    let mut out: Vec<(i32, i32, f64)> = acc.into_iter().map(|((r, c), v)| (r, c, v)).collect();
    for p in points {
        let lam = dofs.multiplier(p.particle, p.k).map(ci);
        let w = dofs.rigid(p.particle).map(ci);
        if !p.active {
            out.extend([(lam[0], lam[0], 1.0), (lam[1], lam[1], 1.0)]);
            continue;
        }
        for c in 0..2 {
            let lever = if c == 0 { p.r[1] } else { -p.r[0] };
            out.extend([(lam[c], w[c], -1.0), (w[c], lam[c], -1.0)]);
            out.extend([(lam[c], w[2], lever), (w[2], lam[c], lever)]);
        }
    }
    for i in 0..dofs.particle_offsets.len() - 1 {
        for w in dofs.rigid(i) {
            out.push((ci(w), ci(w), 0.0));
        }
    }
    // Contact slots: identity (an unused slot's own row; a rough scale for a used one).
    for s in 0..dofs.contact_slots {
        let mu = ci(dofs.contact(s));
        out.push((mu, mu, 1.0));
    }
    // Merge duplicates ((λ, ω) pairs appear once per point; (W, W) once): sum by key.
    let mut merged: HashMap<(i32, i32), f64> = HashMap::new();
    for (r, c, v) in out {
        *merged.entry((r, c)).or_default() += v;
    }
    let mut v: Vec<(i32, i32, f64)> = merged.into_iter().map(|((r, c), v)| (r, c, v)).collect();
    v.sort_unstable_by_key(|e| (e.0, e.1));
    v
}
