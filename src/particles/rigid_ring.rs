//! The rigid-ring description (Hwang et al., paper §2.3): each particle boundary carries N_cp
//! collocation points x_k, and point collocation of eq. (35) imposes
//! u(x_k) = U_i + ω_i × (x_k - X_i) through a multiplier λ_k. This module places the points
//! and evaluates the Q2 basis of the cell containing each one.
use super::Disk;
use crate::fem::geometry::map_point;
use crate::mesh::{locate::CellLocator, Mesh};

/// One collocation point, located in the mesh.
#[derive(Debug, Clone, Copy)]
pub struct RingPoint {
    /// Owning particle i and point index k on its ring.
    pub particle: usize,
    pub k: usize,
    /// Cell containing x_k and the Q2 shape values N_a(x_k) there.
    pub cell: usize,
    pub n: [f64; 9],
    /// Lever arm r = x_k - X_i [length].
    pub r: [f64; 2],
    /// False when x_k lies within `shadow` of another particle (near contact): its constraint
    /// would nearly repeat the neighbour's and make the system singular, so its multiplier is
    /// set to zero instead (the row layout stays the same).
    pub active: bool,
}

/// A collocation point fell outside the mesh (the particle left the domain).
#[derive(Debug, thiserror::Error)]
#[error("collocation point {k} of particle {particle} at ({x:.6}, {y:.6}) lies outside the mesh")]
pub struct OutsideMesh {
    pub particle: usize,
    pub k: usize,
    pub x: f64,
    pub y: f64,
}

/// Number of collocation points on a particle of `radius` for element size `h`: `density`
/// points per element length crossed by the boundary (the paper's choice is 2, §4.2), at
/// least 8.
pub fn collocation_count(radius: f64, h: f64, density: f64) -> usize {
    ((density * 2.0 * std::f64::consts::PI * radius / h).round() as usize).max(8)
}

/// Spacing of the interior rings of a filled particle [element lengths]: one point per
/// element each way puts about a quarter of the interior velocity nodes under a constraint,
/// so the interior is held rigid without over-constraining the cells (paper §4.2).
const FILL_SPACING_IN_H: f64 = 1.0;

/// Where each particle's collocation points lie: on its boundary ring only (the paper's
/// rigid ring, §2.3), or on that ring and concentric rings filling its interior (the
/// rigid-body description, `stokes.constraint = "area"`).
#[derive(Debug, Clone, PartialEq)]
pub struct RingLayout {
    /// Per particle, its rings as (radius [length], points), outermost first.
    pub rings: Vec<Vec<(f64, usize)>>,
    /// Points per particle, all rings together.
    pub counts: Vec<usize>,
}

impl RingLayout {
    /// The layout for particles of `radii` on a mesh of element length `h`: `outer` points
    /// per boundary ring (`collocation_count` unless given), the ring `shift` element lengths
    /// inside the boundary, and with `fill` the interior rings every `FILL_SPACING_IN_H`
    /// element lengths, each with the same spacing along it, and a point at the centre.
    pub fn new(radii: &[f64], h: f64, spec: &crate::case::StokesSpec) -> Self {
        let fill = spec.constraint == crate::case::ConstraintFill::Area;
        let rings: Vec<Vec<(f64, usize)>> = radii
            .iter()
            .map(|&a| {
                let outer = spec
                    .collocation_points
                    .unwrap_or_else(|| collocation_count(a, h, spec.collocation_density));
                let r0 = a - spec.shift() * h;
                let mut rings = vec![(r0, outer)];
                if fill {
                    let step = FILL_SPACING_IN_H * h;
                    let mut r = r0 - step;
                    while r > 0.5 * step {
                        let n = (2.0 * std::f64::consts::PI * r / step).round() as usize;
                        rings.push((r, n.max(3)));
                        r -= step;
                    }
                    rings.push((0.0, 1));
                }
                rings
            })
            .collect();
        let counts = rings
            .iter()
            .map(|r| r.iter().map(|&(_, n)| n).sum())
            .collect();
        RingLayout { rings, counts }
    }
}

/// The rigid-body constraints of eq. (35) for all particles: on each ring of `ring` (radius
/// r, n points) the points lie at angles θ_i + (k + 1/2) 2π/n, so the rings turn with the
/// particle and two touching particles never put points at the same contact point (which would
/// make two constraint rows equal). Points are numbered k over all of a particle's rings,
/// outermost first. A point beyond an open side of `walls` (a particle leaving
/// through an outflow) constrains nothing. Deterministic and identical on every rank.
pub fn rigid_ring_constraints(
    mesh: &Mesh,
    locator: &CellLocator,
    disks: &[Disk],
    theta: &[f64],
    ring: &RingLayout,
    walls: &super::Walls,
) -> Result<Vec<RingPoint>, OutsideMesh> {
    let bins = super::DiskBins::new(disks);
    // A quarter element: closer than this, two rings constrain the same velocity twice.
    let shadow = 0.25 * mesh.h;
    // Particle i, point k over all its rings, lever arm r.
    let places = ring.rings.iter().enumerate().flat_map(|(i, rings)| {
        let arms = rings.iter().flat_map(move |&(radius, n)| {
            (0..n).map(move |k| {
                let phi = theta[i] + 2.0 * std::f64::consts::PI * (k as f64 + 0.5) / n as f64;
                [radius * phi.cos(), radius * phi.sin()]
            })
        });
        arms.enumerate().map(move |(k, r)| (i, k, r))
    });
    let place = |i: usize, k: usize, r: [f64; 2]| {
        let d = &disks[i];
        let x = [d.center[0] + r[0], d.center[1] + r[1]];
        let Some((cell, xi)) = locator.locate(mesh, x) else {
            return match walls.beyond_open_side(x) {
                None => Err(OutsideMesh {
                    particle: i,
                    k,
                    x: x[0],
                    y: x[1],
                }),
                Some(_) => Ok(RingPoint {
                    particle: i,
                    k,
                    cell: 0,
                    n: [0.0; 9],
                    r,
                    active: false,
                }),
            };
        };
        let coords = mesh.cells[cell].map(|n| mesh.nodes[n]);
        let mut active = true;
        bins.for_each_near(x, shadow, |j| {
            active &= j == i || disks[j].signed_distance(x) > shadow;
        });
        Ok(RingPoint {
            particle: i,
            k,
            cell,
            n: map_point(&coords, xi, 1.0).n,
            r,
            active,
        })
    };
    places.map(|(i, k, r)| place(i, k, r)).collect()
}

/// The boundary-fitted reference (§4.1): the rigid-body constraint at every mesh node on the
/// particle boundary (`nodes`, in order), each evaluated in the first cell containing it, where
/// the Q2 basis is the Kronecker delta of that node.
pub fn boundary_node_constraints(mesh: &Mesh, nodes: &[usize], center: [f64; 2]) -> Vec<RingPoint> {
    let (ptr, cells) = mesh.node_cells();
    nodes
        .iter()
        .enumerate()
        .map(|(k, &node)| {
            let cell = cells[ptr[node]];
            let mut n = [0.0; 9];
            let a = mesh.cells[cell]
                .iter()
                .position(|&m| m == node)
                .expect("incidence");
            n[a] = 1.0;
            let x = mesh.nodes[node];
            RingPoint {
                particle: 0,
                k,
                cell,
                n,
                r: [x[0] - center[0], x[1] - center[1]],
                active: true,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_interpolate_their_own_position() {
        let mesh = crate::mesh::rectangle([-1.0, 1.0], [-1.0, 1.0], 20, 20);
        let loc = CellLocator::new(&mesh);
        let domain = crate::case::Domain::Rectangle {
            x: [-1.0, 1.0],
            y: [-1.0, 1.0],
        };
        let walls = crate::particles::Walls::closed(domain.clone());
        let disks = [Disk {
            center: [0.1, -0.2],
            radius: 0.3,
            mu_r: 2.0,
            law: crate::particles::Law::Linear,
        }];
        let n = collocation_count(0.3, mesh.h, 2.0);
        assert_eq!(n, 38); // 2 · 2π · 0.3 / 0.1 = 37.7
                           // The paper's ring: `n` points per particle of radius 0.3, `shift` element lengths in.
        let layout = |counts: &[usize], shift| {
            let spec = crate::case::StokesSpec {
                collocation_points: Some(counts[0]),
                ring_shift: Some(shift),
                constraint: crate::case::ConstraintFill::Ring,
                ..Default::default()
            };
            RingLayout::new(&vec![0.3; counts.len()], mesh.h, &spec)
        };
        let pts = rigid_ring_constraints(&mesh, &loc, &disks, &[0.4], &layout(&[n], 0.0), &walls)
            .unwrap();
        for p in &pts {
            // Σ N_a x_a reproduces x_k (affine cells).
            let cell = mesh.cells[p.cell];
            let x: [f64; 2] =
                std::array::from_fn(|c| (0..9).map(|a| p.n[a] * mesh.nodes[cell[a]][c]).sum());
            let want = [0.1 + p.r[0], -0.2 + p.r[1]];
            assert!((x[0] - want[0]).abs() < 1e-12 && (x[1] - want[1]).abs() < 1e-12);
            assert!((p.r[0].hypot(p.r[1]) - 0.3).abs() < 1e-14);
        }
        // A filled particle: the ring a - 0.074 h in, rings h apart inside it, and the centre.
        let filled = crate::case::StokesSpec {
            constraint: crate::case::ConstraintFill::Area,
            ..Default::default()
        };
        let area = RingLayout::new(&[0.3], mesh.h, &filled);
        let radii: Vec<f64> = area.rings[0].iter().map(|&(r, _)| r).collect();
        let want = [0.2926, 0.1926, 0.0926, 0.0];
        assert!(
            radii.iter().zip(want).all(|(r, w)| (r - w).abs() < 1e-12),
            "{radii:?}"
        );
        let sizes: Vec<usize> = area.rings[0].iter().map(|&(_, n)| n).collect();
        assert_eq!(sizes, [38, 12, 6, 1]); // the ring as before; 2π r / h inside
        assert_eq!(area.counts, [57]);
        let far = [Disk {
            center: [0.95, 0.0],
            radius: 0.3,
            mu_r: 2.0,
            law: crate::particles::Law::Linear,
        }];
        assert!(
            rigid_ring_constraints(&mesh, &loc, &far, &[0.0], &layout(&[8], 0.0), &walls).is_err()
        );
        // A shifted ring lies `shift` element lengths inside, at the same angles.
        let inner =
            rigid_ring_constraints(&mesh, &loc, &disks, &[0.4], &layout(&[n], 0.25), &walls)
                .unwrap();
        for (p, q) in pts.iter().zip(&inner) {
            assert!((q.r[0].hypot(q.r[1]) - (0.3 - 0.25 * mesh.h)).abs() < 1e-14);
            assert!((q.r[1].atan2(q.r[0]) - p.r[1].atan2(p.r[0])).abs() < 1e-12);
        }
        assert!(pts.iter().all(|p| p.active));
        // Two touching particles: the points near the contact are switched off on both.
        let pair = [
            Disk {
                center: [-0.3, 0.0],
                radius: 0.3,
                mu_r: 2.0,
                law: crate::particles::Law::Linear,
            },
            Disk {
                center: [0.3, 0.0],
                radius: 0.3,
                mu_r: 2.0,
                law: crate::particles::Law::Linear,
            },
        ];
        let pts =
            rigid_ring_constraints(&mesh, &loc, &pair, &[0.0; 2], &layout(&[n, n], 0.0), &walls)
                .unwrap();
        let off: Vec<_> = pts.iter().filter(|p| !p.active).collect();
        assert!((2..=8).contains(&off.len()), "{} points off", off.len());
        assert!(
            off.iter()
                .all(|p| p.r[0].abs() > 0.25 && p.r[1].abs() < 0.1),
            "only near the contact"
        );
    }
}
