//! Topological energy `J_topo = Σ_i Φ(|W_i|)` (paper Sec. V-B) and the tangle test.

use serde::{Deserialize, Serialize};

/// The barrier Φ applied to each `|W_i|`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Barrier {
    /// The paper's Φ(x) = α x².
    Quadratic {
        /// Weight α.
        alpha: f64,
    },
    /// The reference code's Φ(x) = −ln(1 − (x/scale)²), continued linearly (C¹) for `x/scale ≥ knee`,
    /// so it stays finite past the pole.
    Log {
        /// The pole of the barrier (0.8 in the reference code).
        scale: f64,
        /// Where the log turns linear, as a fraction of `scale` (0.95 in the reference code).
        knee: f64,
    },
}

impl Default for Barrier {
    fn default() -> Self {
        Barrier::Quadratic { alpha: 1.0 }
    }
}

impl Barrier {
    /// The reference code's log barrier.
    pub const REFERENCE_LOG: Barrier = Barrier::Log { scale: 0.8, knee: 0.95 };

    /// Φ(x) for `x = |W| ≥ 0`.
    pub fn phi(&self, x: f64) -> f64 {
        match *self {
            Barrier::Quadratic { alpha } => alpha * x * x,
            Barrier::Log { scale, knee } => {
                let u = x / scale;
                if u < knee {
                    -(1.0 - u * u).ln()
                } else {
                    let f = -(1.0 - knee * knee).ln();
                    let df = 2.0 * knee / (1.0 - knee * knee);
                    f + df * (u - knee)
                }
            }
        }
    }

    /// `J_topo = Σ Φ(|W_i|)` of a winding vector.
    pub fn energy(&self, winding: &[f64]) -> f64 {
        winding.iter().map(|w| self.phi(w.abs())).sum()
    }
}

/// The paper's tangle threshold `W_th`.
pub const DEFAULT_THRESHOLD: f64 = 0.95;

/// The tangle-free constraint `max_i |W_i| < W_th` (paper Sec. IV): the one test that every planner,
/// the back-end and the benchmark apply to a winding vector. A NaN winding never passes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Veto {
    /// `W_th`.
    pub threshold: f64,
}

impl Default for Veto {
    fn default() -> Self {
        Self { threshold: DEFAULT_THRESHOLD }
    }
}

impl Veto {
    /// The veto at `threshold`.
    pub fn new(threshold: f64) -> Self {
        Self { threshold }
    }
    /// Whether a tether of winding vector `winding` is tangle-free.
    pub fn allows(&self, winding: &[f64]) -> bool {
        winding.iter().all(|w| w.abs() < self.threshold)
    }
    /// [`Veto::allows`] of `base + add` (windings add over concatenation), without allocating.
    pub fn allows_sum(&self, base: &[f64], add: &[f64]) -> bool {
        base.len() == add.len() && base.iter().zip(add).all(|(a, b)| (a + b).abs() < self.threshold)
    }
}

/// Tangled when `max_i |W_i| ≥ threshold`: the negation of [`Veto::allows`].
pub fn is_tangled(winding: &[f64], threshold: f64) -> bool {
    !Veto::new(threshold).allows(winding)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadratic_and_log() {
        assert_eq!(Barrier::default().energy(&[0.5, -2.0]), 0.25 + 4.0);
        let b = Barrier::REFERENCE_LOG;
        assert!((b.phi(0.4) + (1.0f64 - 0.25).ln()).abs() < 1e-15);
        // Continuous at the knee, finite and increasing beyond the pole.
        let k = 0.8 * 0.95;
        assert!((b.phi(k - 1e-9) - b.phi(k + 1e-9)).abs() < 1e-6);
        assert!(b.phi(1.0).is_finite() && b.phi(1.0) > b.phi(0.9));
        assert!(is_tangled(&[0.1, -0.95], 0.95) && !is_tangled(&[0.94], 0.95));
        assert!(is_tangled(&[f64::NAN], 0.95), "a NaN winding never passes");
        let v = Veto::default();
        assert!(v.allows_sum(&[0.5, -0.5], &[0.4, -0.4]) && !v.allows_sum(&[0.5], &[0.45]));
    }
}
