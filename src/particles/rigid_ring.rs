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

/// How many collocation points each particle's ring has, and how far inside the boundary it
/// lies [element lengths].
#[derive(Debug, Clone, PartialEq)]
pub struct RingLayout {
    pub counts: Vec<usize>,
    pub shift: f64,
}

/// The rigid-ring constraints of eq. (35) for all particles: N_cp[i] points evenly spaced on
/// particle i's boundary, at angles θ_i + (k + 1/2) 2π/N_cp, so the ring turns with the
/// particle and two touching particles never put points at the same contact point (which would
/// make two constraint rows equal). The ring lies `shift` element lengths inside the boundary
/// (0: on it, as in the paper). A point beyond an open side of `walls` (a particle leaving
/// through an outflow) constrains nothing. Deterministic and identical on every rank.
pub fn rigid_ring_constraints(
    mesh: &Mesh,
    locator: &CellLocator,
    disks: &[Disk],
    theta: &[f64],
    ring: &RingLayout,
    walls: &super::Walls,
) -> Result<Vec<RingPoint>, OutsideMesh> {
    let counts = &ring.counts;
    let bins = super::DiskBins::new(disks);
    // A quarter element: closer than this, two rings constrain the same velocity twice.
    let shadow = 0.25 * mesh.h;
    let mut points = Vec::with_capacity(counts.iter().sum());
    for (i, d) in disks.iter().enumerate() {
        for k in 0..counts[i] {
            let phi = theta[i] + 2.0 * std::f64::consts::PI * (k as f64 + 0.5) / counts[i] as f64;
            let radius = d.radius - ring.shift * mesh.h;
            let r = [radius * phi.cos(), radius * phi.sin()];
            let x = [d.center[0] + r[0], d.center[1] + r[1]];
            let Some((cell, xi)) = locator.locate(mesh, x) else {
                if walls.beyond_open_side(x).is_none() {
                    return Err(OutsideMesh {
                        particle: i,
                        k,
                        x: x[0],
                        y: x[1],
                    });
                }
                points.push(RingPoint {
                    particle: i,
                    k,
                    cell: 0,
                    n: [0.0; 9],
                    r,
                    active: false,
                });
                continue;
            };
            let coords = mesh.cells[cell].map(|n| mesh.nodes[n]);
            let n = map_point(&coords, xi, 1.0).n;
            let mut active = true;
            bins.for_each_near(x, shadow, |j| {
                active &= j == i || disks[j].signed_distance(x) > shadow;
            });
            points.push(RingPoint {
                particle: i,
                k,
                cell,
                n,
                r,
                active,
            });
        }
    }
    Ok(points)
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
        let layout = |counts: &[usize], shift| RingLayout {
            counts: counts.to_vec(),
            shift,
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
        let far = [Disk {
            center: [0.95, 0.0],
            radius: 0.1,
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
