//! Fractional winding numbers (paper Eq. 1).
//!
//! For a polyline `q_0 … q_n` and a point `o`, `W = (1/2π) Σ atan2(v_i × v_{i+1}, v_i · v_{i+1})`
//! with `v_i = q_i − o`: the exact integral of Eq. 1 over straight segments.
//! [`winding_number`] evaluates the same sum without one `atan2` per segment: the total angle is
//! `arg(v_n) − arg(v_0)` plus `2π` for each signed crossing of the branch cut of `atan2` (the ray
//! from `o` towards −x), which needs only a sign test per crossing. Both agree to rounding.

use tmpd_geom::Vec2;

const TAU: f64 = std::f64::consts::TAU;

/// Eq. 1 over one straight segment: the signed angle it sweeps about `o`, in turns.
pub fn segment_winding(a: Vec2, b: Vec2, o: Vec2) -> f64 {
    let (a, b) = (a - o, b - o);
    a.cross(b).atan2(a.dot(b)) / TAU
}

/// Adds the winding of the segment `a`–`b` about every centre to `acc` (one `atan2` per centre:
/// the cheapest form for a single segment, as in tree planners).
pub fn add_segment_winding(a: Vec2, b: Vec2, centers: &[Vec2], acc: &mut [f64]) {
    for (w, &o) in acc.iter_mut().zip(centers) {
        *w += segment_winding(a, b, o);
    }
}

/// Winding number of the polyline about `o`, as the literal Σ atan2 of Eq. 1 (reference form).
pub fn winding_number_atan2(points: &[Vec2], o: Vec2) -> f64 {
    points.windows(2).map(|w| segment_winding(w[0], w[1], o)).sum()
}

/// Principal argument in `(−π, π]`, with `−0.0` read as `+0.0`: a point level with the centre
/// counts as above it, as in [`cut_crossing`].
fn arg(v: Vec2) -> f64 {
    (v.y + 0.0).atan2(v.x)
}

/// The angle of `p` about `o` in turns, in `(−½, ½]`.
pub fn angle_turns(p: Vec2, o: Vec2) -> f64 {
    arg(p - o) / TAU
}

/// Signed crossing of the branch cut of `o` (the ray towards −x, its points level with `o` counted
/// as above) by the segment `p→q`: +1 crossing downwards, −1 upwards, else 0. The winding of a
/// polyline about `o` is `angle_turns(end) − angle_turns(start) + Σ cut_crossing`.
pub fn cut_crossing(p: Vec2, q: Vec2, o: Vec2) -> i64 {
    let (a, b) = (p - o, q - o);
    let (au, bu) = (a.y >= 0.0, b.y >= 0.0);
    // The crossing lies at x < 0 iff the turn has the sign of the direction of travel.
    let c = a.cross(b);
    (au & !bu & (c > 0.0)) as i64 - (!au & bu & (c < 0.0)) as i64
}

/// Winding number of the polyline about `o` (Eq. 1), fast form; `0` for fewer than two points.
pub fn winding_number(points: &[Vec2], o: Vec2) -> f64 {
    winding_vector(points, &[o])[0]
}

/// The winding vector: one winding number per reference point (obstacle centre), in order.
///
/// The signed crossings of every centre's branch cut are found in one sweep: with the centres
/// sorted by `y`, a segment can only cross the cuts of the centres whose `y` it passes, which an
/// index into the sorted list tracks as the path moves. The cost is one step per point plus one
/// per crossing, instead of one `atan2` per point and centre.
pub fn winding_vector(points: &[Vec2], centers: &[Vec2]) -> Vec<f64> {
    let (Some(&first), Some(&last)) = (points.first(), points.last()) else { return vec![0.0; centers.len()] };
    let turns = cut_turns(points, centers, &CutOrder::new(centers));
    centers.iter().zip(turns).map(|(&o, n)| angle_turns(last, o) - angle_turns(first, o) + n as f64).collect()
}

/// The centres sorted by `y`, as [`winding_vector`]'s sweep visits them: made once per scene by
/// whoever sweeps many paths over the same centres.
#[derive(Debug)]
pub(crate) struct CutOrder {
    order: Vec<usize>,
    ys: Vec<f64>,
}

impl CutOrder {
    pub(crate) fn new(centers: &[Vec2]) -> Self {
        let mut order: Vec<usize> = (0..centers.len()).collect();
        order.sort_by(|&i, &j| centers[i].y.total_cmp(&centers[j].y));
        let ys = order.iter().map(|&i| centers[i].y).collect();
        Self { order, ys }
    }
}

/// Per centre, the signed crossings of its branch cut by the polyline (the sweep of
/// [`winding_vector`]; `cuts` made from the same `centers`).
pub(crate) fn cut_turns(points: &[Vec2], centers: &[Vec2], cuts: &CutOrder) -> Vec<i64> {
    let (order, ys) = (&cuts.order, &cuts.ys);
    let mut turns = vec![0i64; centers.len()];
    let Some(first) = points.first() else { return turns };
    // Centres `order[..k]` lie level with or below the current point ("it is above their cut").
    let mut k = ys.partition_point(|&y| y <= first.y);
    for w in points.windows(2) {
        let (p, q) = (w[0], w[1]);
        // Only the centres whose level the segment passes can have their cut crossed.
        while k < ys.len() && ys[k] <= q.y {
            turns[order[k]] += cut_crossing(p, q, centers[order[k]]);
            k += 1;
        }
        while k > 0 && ys[k - 1] > q.y {
            turns[order[k - 1]] += cut_crossing(p, q, centers[order[k - 1]]);
            k -= 1;
        }
    }
    turns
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
        let p = vec![
            Vec2::new(-1.0, 0.0),
            Vec2::new(0.0, -1.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.0, 1.0),
            Vec2::new(-1.0, -0.0),
        ];
        assert!((winding_number(&p, o) - winding_number_atan2(&p, o)).abs() < 1e-12);
        assert!((winding_number(&p, o) - 1.0).abs() < 1e-12);
    }
}
