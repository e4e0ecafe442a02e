//! Fractional winding numbers (paper Eq. 1).
//!
//! For a polyline `q_0 … q_n` and a point `o`, `W = (1/2π) Σ atan2(v_i × v_{i+1}, v_i · v_{i+1})`
//! with `v_i = q_i − o`: the exact integral of Eq. 1 over straight segments.
//! [`winding_number`] evaluates the same sum without one `atan2` per segment: the total angle is
//! `arg(v_n) − arg(v_0)` plus `2π` for each signed crossing of the branch cut of `atan2` (the ray
//! from `o` towards −x), which needs only a sign test per segment. Both agree to rounding.

use tmpd_geom::Vec2;

const TAU: f64 = std::f64::consts::TAU;

/// Winding number of the polyline about `o`, as the literal Σ atan2 of Eq. 1 (reference form).
pub fn winding_number_atan2(points: &[Vec2], o: Vec2) -> f64 {
    points
        .windows(2)
        .map(|w| {
            let (a, b) = (w[0] - o, w[1] - o);
            a.cross(b).atan2(a.dot(b))
        })
        .sum::<f64>()
        / TAU
}

/// Net signed crossings of the ray `{o + t(−1, 0), t > 0}` (upper half taken as `y ≥ 0`).
fn branch_crossings(points: &[Vec2], o: Vec2) -> i64 {
    let mut n = 0i64;
    for w in points.windows(2) {
        let (a, b) = (w[0] - o, w[1] - o);
        let (au, bu) = (a.y >= 0.0, b.y >= 0.0);
        if au != bu {
            let c = a.cross(b);
            // Down across the cut (arg jumps +π → −π) when the crossing lies at x < 0.
            if au && c > 0.0 {
                n += 1;
            } else if !au && c < 0.0 {
                n -= 1;
            }
        }
    }
    n
}

/// Principal argument in `(−π, π]`, with `−0.0` read as `+0.0` so it matches [`branch_crossings`].
fn arg(v: Vec2) -> f64 {
    (v.y + 0.0).atan2(v.x)
}

/// Winding number of the polyline about `o` (Eq. 1), fast form; `0` for fewer than two points.
pub fn winding_number(points: &[Vec2], o: Vec2) -> f64 {
    let (Some(&first), Some(&last)) = (points.first(), points.last()) else { return 0.0 };
    if points.len() < 2 {
        return 0.0;
    }
    (arg(last - o) - arg(first - o)) / TAU + branch_crossings(points, o) as f64
}

/// The winding vector: one winding number per reference point (obstacle centre), in order.
pub fn winding_vector(points: &[Vec2], centers: &[Vec2]) -> Vec<f64> {
    centers.iter().map(|&c| winding_number(points, c)).collect()
}

/// `max_i |w_i|` (0 for an empty vector).
pub fn max_abs(w: &[f64]) -> f64 {
    w.iter().fold(0.0, |m, x| m.max(x.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(turns: f64, n: usize, c: Vec2, r: f64) -> Vec<Vec2> {
        (0..=n)
            .map(|i| {
                let t = TAU * turns * i as f64 / n as f64;
                c + Vec2::new(t.cos(), t.sin()) * r
            })
            .collect()
    }

    #[test]
    fn full_and_partial_loops() {
        let o = Vec2::new(0.3, -0.2);
        for turns in [1.0, 2.0, -1.0, 1.2, -2.7, 0.25] {
            let p = circle(turns, 500, o, 0.4);
            assert!((winding_number(&p, o) - turns).abs() < 1e-12, "{turns}");
            assert!((winding_number_atan2(&p, o) - turns).abs() < 1e-12);
        }
        // A point outside the loop is not wound.
        assert!(winding_number(&circle(1.0, 100, o, 0.4), Vec2::new(2.0, 0.0)).abs() < 1e-12);
    }

    #[test]
    fn segment_touching_the_cut() {
        // Vertices exactly on the −x ray, and −0.0 coordinates.
        let o = Vec2::new(0.0, 0.0);
        let p = vec![Vec2::new(-1.0, 0.0), Vec2::new(0.0, -1.0), Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0), Vec2::new(-1.0, -0.0)];
        assert!((winding_number(&p, o) - winding_number_atan2(&p, o)).abs() < 1e-12);
        assert!((winding_number(&p, o) - 1.0).abs() < 1e-12);
    }
}
