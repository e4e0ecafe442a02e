//! Per-dimension min/max normalisation of positions to [-1, 1] (MPD), stored with the model.

use crate::DiffusionError;
use serde::{Deserialize, Serialize};
use tmpd_geom::Vec2;

/// Maps world positions to the model's [-1, 1]² and back.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Normalizer {
    /// Per-dimension minimum of the training data.
    pub min: [f64; 2],
    /// Per-dimension maximum of the training data.
    pub max: [f64; 2],
}

impl Normalizer {
    /// The min/max of a set of points (a degenerate dimension gets a unit range).
    pub fn fit(points: impl IntoIterator<Item = [f32; 2]>) -> Self {
        let (mut min, mut max) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in points {
            for d in 0..2 {
                min[d] = min[d].min(p[d] as f64);
                max[d] = max[d].max(p[d] as f64);
            }
        }
        for d in 0..2 {
            if max[d].partial_cmp(&min[d]) != Some(std::cmp::Ordering::Greater) {
                let c = if min[d].is_finite() { min[d] } else { 0.0 };
                (min[d], max[d]) = (c - 1.0, c + 1.0);
            }
        }
        Self { min, max }
    }

    /// Checks that both ranges are finite and not empty, so that normalising divides by a
    /// positive width.
    pub fn validate(&self) -> Result<(), DiffusionError> {
        let ok = (0..2).all(|d| self.min[d].is_finite() && self.max[d].is_finite() && self.max[d] > self.min[d]);
        if ok {
            Ok(())
        } else {
            Err(DiffusionError::invalid("normalizer", self, "finite, with max > min in each dimension"))
        }
    }

    /// World → model.
    pub fn normalize(&self, p: Vec2) -> [f64; 2] {
        [0, 1].map(|d| 2.0 * ([p.x, p.y][d] - self.min[d]) / (self.max[d] - self.min[d]) - 1.0)
    }

    /// Model → world.
    pub fn unnormalize(&self, x: [f64; 2]) -> Vec2 {
        let [a, b] = [0, 1].map(|d| self.min[d] + (x[d] + 1.0) * 0.5 * (self.max[d] - self.min[d]));
        Vec2::new(a, b)
    }

    /// d world / d model, per dimension (for chain-ruling world-space cost gradients).
    pub fn scale(&self) -> [f64; 2] {
        [0, 1].map(|d| 0.5 * (self.max[d] - self.min[d]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_range() {
        let n = Normalizer::fit([[-0.5, 2.0], [1.5, 4.0], [0.0, 3.0]]);
        assert_eq!(n.normalize(Vec2::new(-0.5, 2.0)), [-1.0, -1.0]);
        assert_eq!(n.normalize(Vec2::new(1.5, 4.0)), [1.0, 1.0]);
        let p = Vec2::new(0.25, 3.5);
        assert!(n.unnormalize(n.normalize(p)).dist(p) < 1e-15);
        assert_eq!(n.scale(), [1.0, 1.0]);
        let flat = Normalizer::fit([[1.0, 1.0]]);
        assert!(flat.normalize(Vec2::new(1.0, 1.0)).iter().all(|x| x.is_finite()));
        assert!(n.validate().is_ok() && flat.validate().is_ok());
    }

    #[test]
    fn an_empty_or_non_finite_range_is_invalid() {
        for (min, max) in [([0.0, 0.0], [1.0, 0.0]), ([0.0, 0.0], [1.0, f64::NAN]), ([0.0, 2.0], [1.0, 1.0])] {
            let n = Normalizer { min, max };
            assert!(matches!(n.validate(), Err(DiffusionError::InvalidConfig { field: "normalizer", .. })), "{n:?}");
        }
    }
}
