//! Particles: rigid disks, replicated on every rank, and the spatial bins that make every
//! per-point or per-pair query O(1) instead of a loop over all particles.
pub mod bins;
pub mod contact;
pub mod groups;
pub mod motion;
pub mod rigid_ring;
pub mod stability;
pub mod unilateral;
pub mod walls;

pub use crate::magnetics::law::Law;
pub use bins::DiskBins;
pub use walls::Walls;

/// A rigid circular particle [length units of the case].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disk {
    /// Centre X_i.
    pub center: [f64; 2],
    /// Radius R_i.
    pub radius: f64,
    /// Relative permeability μ_p/μ_0 inside the disk (eq. 6); its low-field value for a
    /// saturating law.
    pub mu_r: f64,
    /// Magnetisation law (`Law::Linear`: M = (μ_r − 1) H).
    pub law: Law,
}

impl Disk {
    /// Signed distance of `x` to this disk's boundary: |x - X_i| - R_i (one term of eq. 7).
    pub fn signed_distance(&self, x: [f64; 2]) -> f64 {
        (x[0] - self.center[0]).hypot(x[1] - self.center[1]) - self.radius
    }
}
