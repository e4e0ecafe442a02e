//! Clamped cubic B-spline smoothing of a polyline, resampled to a fixed number of waypoints
//! (MPD's expert pipeline: RRTConnect → B-spline → GPMP).

use serde::{Deserialize, Serialize};
use tmpd_geom::Vec2;

/// Smoothing parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BSplineConfig {
    /// Control points are inserted along the polyline so that no control leg is longer than this
    /// (more control points: the curve stays closer to the polyline).
    pub max_control_spacing: f64,
}

impl Default for BSplineConfig {
    fn default() -> Self {
        Self { max_control_spacing: 0.15 }
    }
}

/// The polyline's vertices with extra points so no leg exceeds `spacing`, and at least 4 points.
fn control_points(path: &[Vec2], spacing: f64) -> Vec<Vec2> {
    let mut out = vec![path[0]];
    for w in path.windows(2) {
        let k = ((w[0].dist(w[1]) / spacing).ceil() as usize).max(1);
        out.extend((1..=k).map(|j| w[0].lerp(w[1], j as f64 / k as f64)));
    }
    while out.len() < 4 {
        // Split the longest leg.
        let i = (0..out.len() - 1)
            .max_by(|&i, &j| out[i].dist(out[i + 1]).total_cmp(&out[j].dist(out[j + 1])))
            .unwrap_or(0);
        let mid = out[i].lerp(out[i + 1], 0.5);
        out.insert(i + 1, mid);
    }
    out
}

/// Evaluates the clamped cubic B-spline with control points `c` at `u ∈ [0, 1]` (de Boor).
pub fn eval_clamped_cubic(c: &[Vec2], u: f64) -> Vec2 {
    let n = c.len();
    let spans = n - 3;
    // Knots: 0,0,0,0, 1/spans, ..., 1,1,1,1 (uniform interior knots).
    let knot = |i: usize| -> f64 { (i.saturating_sub(3).min(spans)) as f64 / spans as f64 };
    let s = ((u * spans as f64).floor() as usize).min(spans - 1); // span index
    let k = s + 3; // knot interval [t_k, t_{k+1})
    let mut d: Vec<Vec2> = (0..4).map(|j| c[s + j]).collect();
    for r in 1..=3 {
        for j in (r..=3).rev() {
            let i = k - 3 + j;
            let (t0, t1) = (knot(i), knot(i + 4 - r));
            let a = if t1 > t0 { (u - t0) / (t1 - t0) } else { 0.0 };
            d[j] = d[j - 1].lerp(d[j], a);
        }
    }
    d[3]
}

/// Smooths `path` (≥ 2 points) into `n` waypoints from its start to its end.
pub fn smooth(path: &[Vec2], n: usize, cfg: &BSplineConfig) -> Vec<Vec2> {
    let c = control_points(path, cfg.max_control_spacing);
    (0..n).map(|i| eval_clamped_cubic(&c, i as f64 / (n - 1) as f64)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamped_ends_and_straight_lines_stay_straight() {
        let p = vec![Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0)];
        let s = smooth(&p, 64, &BSplineConfig::default());
        assert_eq!(s.len(), 64);
        assert!(s[0].dist(p[0]) < 1e-15 && s[63].dist(p[1]) < 1e-12);
        assert!(s.iter().all(|q| q.y.abs() < 1e-15));
        assert!(s.windows(2).all(|w| w[1].x > w[0].x), "monotone along a straight line");
    }

    #[test]
    fn corner_is_rounded_inside_the_control_hull() {
        let p = vec![Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 1.0)];
        let s = smooth(&p, 64, &BSplineConfig::default());
        assert!(s.iter().all(|q| q.x >= -1e-12 && q.x <= 1.0 + 1e-12 && q.y >= -1e-12 && q.y <= 1.0 + 1e-12));
        assert!(s.iter().all(|q| q.dist(Vec2::new(1.0, 0.0)) > 0.01), "the corner is cut");
        // Partition of unity: a constant control polygon gives a constant curve.
        let c = vec![Vec2::new(0.3, 0.4); 7];
        assert!((0..=10).all(|i| eval_clamped_cubic(&c, i as f64 / 10.0).dist(c[0]) < 1e-15));
    }
}
