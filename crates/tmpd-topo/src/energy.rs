//! Topological energy `J_topo = Σ_i Φ(|W_i|)` (paper Sec. V-B) and the tangle test.

use crate::winding::segment_winding;
use serde::{Deserialize, Serialize};
use tmpd_geom::Vec2;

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
    /// Whether history (winding vector `base`) ∪ every prefix of `path` is tangle-free: the
    /// [`VetoMode::Along`] test ([`max_abs_winding_along`] below the threshold).
    pub fn allows_along(&self, base: &[f64], path: &[Vec2], centers: &[Vec2]) -> bool {
        base.len() == centers.len() && max_abs_winding_along(base, path, centers) < self.threshold
    }
}

/// When the tangle-free constraint is checked along a path (issue 16).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VetoMode {
    /// The paper's: on the taut tether of history ∪ path, once the path is done.
    #[default]
    End,
    /// At every instant: on history ∪ every prefix of the path, so that a path may not wind an
    /// obstacle past the threshold and back ([`max_abs_winding_along`]).
    Along,
}

/// `max_i |base_i + W_i(path[..=j])|` maximised over the prefixes `j ≥ 1` of `path` (the motion;
/// for a path of fewer than two points, `max_i |base_i|`), with `W` the winding vector about
/// `centers` and `base` the history's: the worst the tether gets while the path is followed.
/// A NaN anywhere gives NaN, so that [`Veto::allows_along`] refuses it.
///
/// Checking the vertices is exact, not a sampling: along one straight segment the direction to a
/// point it does not pass through turns one way only, by less than half a turn, so each
/// `base_i + W_i` moves monotonically between its values at the segment's two ends, and a monotone
/// function's `|·|` is largest at an end of the interval.
pub fn max_abs_winding_along(base: &[f64], path: &[Vec2], centers: &[Vec2]) -> f64 {
    // `f64::max` drops a NaN; this keeps it.
    let nan_max = |m: f64, x: f64| if m.is_nan() || x.is_nan() { f64::NAN } else { m.max(x) };
    let worst = |w: &[f64]| w.iter().fold(0.0, |m, x| nan_max(m, x.abs()));
    let mut w = base.to_vec();
    if path.len() < 2 {
        return worst(&w);
    }
    let mut max = 0.0;
    for s in path.windows(2) {
        for (wi, &o) in w.iter_mut().zip(centers) {
            *wi += segment_winding(s[0], s[1], o);
        }
        max = nan_max(max, worst(&w));
    }
    max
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

    /// `n + 1` points on the circle of radius `r` about the origin, from angle `from_turns` to `to_turns`.
    fn arc(from_turns: f64, to_turns: f64, n: usize, r: f64) -> Vec<Vec2> {
        (0..=n)
            .map(|i| {
                let t = std::f64::consts::TAU * (from_turns + (to_turns - from_turns) * i as f64 / n as f64);
                Vec2::new(t.cos(), t.sin()) * r
            })
            .collect()
    }

    #[test]
    fn running_maximum_at_the_vertices_equals_a_dense_sampling_of_every_instant() {
        let centers = [Vec2::new(0.0, 0.0), Vec2::new(0.5, 0.3), Vec2::new(-0.4, -0.6)];
        // Long, coarse segments that sweep far around the centres, back and forth.
        let path = vec![
            Vec2::new(1.0, 0.1),
            Vec2::new(-0.2, 1.1),
            Vec2::new(-1.0, -0.3),
            Vec2::new(0.9, -0.9),
            Vec2::new(0.8, 0.9),
            Vec2::new(-0.9, 0.2),
            Vec2::new(1.0, 0.0),
        ];
        let base = [0.3, -0.7, 0.1];
        let mut dense = vec![path[0]];
        for s in path.windows(2) {
            dense.extend((1..=2000).map(|i| s[0] + (s[1] - s[0]) * (i as f64 / 2000.0)));
        }
        let at_vertices = max_abs_winding_along(&base, &path, &centers);
        let sampled = max_abs_winding_along(&base, &dense, &centers);
        assert!((at_vertices - sampled).abs() < 1e-9, "{at_vertices} vs {sampled}");
        // The running maximum is never below the end state, and it is the end state for a path
        // that winds one way only.
        let end: Vec<f64> = base.iter().zip(crate::winding_vector(&path, &centers)).map(|(b, w)| b + w).collect();
        assert!(at_vertices >= crate::max_abs(&end) - 1e-12);
        let one_way = arc(0.0, 0.3, 10, 0.5);
        let w = max_abs_winding_along(&[0.2], &one_way, &centers[..1]);
        assert!((w - 0.5).abs() < 1e-12, "{w}");
        assert_eq!(max_abs_winding_along(&[0.4, -0.6], &one_way[..1], &centers[..2]), 0.6, "no motion: the history");
        assert!(max_abs_winding_along(&[f64::NAN], &one_way, &centers[..1]).is_nan());
    }

    #[test]
    fn along_refuses_a_path_that_winds_past_the_threshold_and_back_which_end_accepts() {
        // History 0.8 turns about the origin; the path goes on to 0.97 and back to 0.83.
        let o = [Vec2::new(0.0, 0.0)];
        let path: Vec<Vec2> =
            arc(0.8, 0.97, 20, 0.6).into_iter().chain(arc(0.97, 0.83, 20, 0.6).into_iter().skip(1)).collect();
        let veto = Veto::default();
        let end = 0.8 + crate::winding_vector(&path, &o)[0];
        assert!((end - 0.83).abs() < 1e-9 && veto.allows(&[end]), "the end passes");
        assert!(!veto.allows_along(&[0.8], &path, &o), "an instant does not");
        assert!(veto.allows_along(&[0.8], &arc(0.8, 0.9, 10, 0.6), &o));
        assert!(!veto.allows_along(&[0.8], &path, &[]), "a base of another length never passes");
        assert_eq!(VetoMode::default(), VetoMode::End, "the paper's");
    }
}
