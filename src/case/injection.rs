//! `[injection]` and `[capture]`: particles that enter a channel through its inflow, and the
//! ones a wall holds.
//!
//! ```toml
//! [injection]
//! rate = 2.0              # particles per unit time (or times = [0.0, 0.5, ...])
//! band = [0.2, 0.8]       # centre positions across the inlet
//! radius = 0.05
//! mu_r = 2.0
//! seed = 1
//! [capture]
//! hold_time = 0.5
//! remove = false
//! ```
use serde::{Deserialize, Serialize};

use super::{parse, LawKind, ParticleSpec};

/// `[injection]` (optional): particles fed in through the inflow side.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Injection {
    /// Particles per unit time, at t = 0, 1/rate, 2/rate, ...
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate: Option<f64>,
    /// Or the injection times, ascending.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub times: Option<Vec<f64>>,
    /// The centres' range across the inlet `[s0, s1]` (y for a left or right inflow, x for a
    /// bottom or top one), drawn uniformly.
    #[serde(deserialize_with = "parse::pair")]
    pub band: [f64; 2],
    pub radius: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mu_r: Option<f64>,
    #[serde(default, skip_serializing_if = "LawKind::is_linear")]
    pub law: LawKind,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chi0: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ms: Option<f64>,
    /// Seed of the positions across the band (the same seed gives the same run).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub seed: u64,
}

impl Injection {
    /// The particle of injection `k` at `center` (its material from this table).
    pub fn particle(&self, center: [f64; 2]) -> ParticleSpec {
        ParticleSpec {
            center,
            radius: self.radius,
            mu_r: self.mu_r,
            law: self.law,
            chi0: self.chi0,
            ms: self.ms,
            force: [0.0; 2],
            torque: 0.0,
        }
    }

    /// The time of injection `k`, if there is one.
    pub fn time(&self, k: usize) -> Option<f64> {
        match (&self.times, self.rate) {
            (Some(times), _) => times.get(k).copied(),
            (None, Some(rate)) => Some(k as f64 / rate),
            (None, None) => None,
        }
    }

    /// Where across the band injection `k` enters, in [0, 1): a hash of (seed, k), so a run
    /// continued from a checkpoint draws the same positions without a generator's state.
    pub fn fraction(&self, k: usize) -> f64 {
        // SplitMix64 (Steele, Lea & Flood 2014) of the seed's k-th increment.
        let mut z = self
            .seed
            .wrapping_add((k as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn is_zero(v: &u64) -> bool {
    *v == 0
}

/// `[capture]` (optional): a particle held against a wall counts as captured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Capture {
    /// How long a particle must stay within `contact.min_gap` of a wall.
    pub hold_time: f64,
    /// Remove a captured particle from the run (default: it stays).
    #[serde(default)]
    pub remove: bool,
}
