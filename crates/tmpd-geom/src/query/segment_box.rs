//! Exact minimum signed distance between a segment and an axis-aligned box.

use super::point_box::point_box;
use super::segment_circle::{point_segment_distance, segment_circle_entry};
use crate::Vec2;

/// Parameter interval of the segment `a + t (b - a)`, `t ∈ [0, 1]`, inside the closed box (slab test).
fn clip(a: Vec2, b: Vec2, lo: Vec2, hi: Vec2) -> Option<(f64, f64)> {
    let d = b - a;
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, dp, l, h) in [(a.x, d.x, lo.x, hi.x), (a.y, d.y, lo.y, hi.y)] {
        if dp == 0.0 {
            if p < l || p > h {
                return None;
            }
        } else {
            let (mut u, mut v) = ((l - p) / dp, (h - p) / dp);
            if u > v {
                std::mem::swap(&mut u, &mut v);
            }
            t0 = t0.max(u);
            t1 = t1.min(v);
            if t0 > t1 {
                return None;
            }
        }
    }
    Some((t0, t1))
}

/// First parameter `t ∈ [0, 1]` where the segment enters the box grown by `inflate` (a rounded
/// box: two crossed rectangles and four corner discs), `Some(0)` when `a` is inside, else `None`.
pub fn segment_box_entry(a: Vec2, b: Vec2, center: Vec2, half_extents: Vec2, inflate: f64) -> Option<f64> {
    let h = half_extents;
    let rects = [Vec2::new(h.x + inflate, h.y), Vec2::new(h.x, h.y + inflate)];
    let corners =
        [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(sx, sy)| center + Vec2::new(sx * h.x, sy * h.y));
    let from_rects = rects.into_iter().filter_map(|r| clip(a, b, center - r, center + r).map(|(t0, _)| t0));
    let from_discs =
        corners.into_iter().filter_map(|c| if inflate > 0.0 { segment_circle_entry(a, b, c, inflate) } else { None });
    from_rects.chain(from_discs).reduce(f64::min)
}

/// Whether segments `a`–`b` and `c`–`d` intersect (closed segments, exact sign tests on f64).
fn segments_intersect(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> bool {
    let o = |p: Vec2, q: Vec2, r: Vec2| (q - p).cross(r - p);
    let (d1, d2, d3, d4) = (o(c, d, a), o(c, d, b), o(a, b, c), o(a, b, d));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0)) && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0)) {
        return true;
    }
    let on = |p: Vec2, q: Vec2, r: Vec2, orient: f64| {
        orient == 0.0 && r.x >= p.x.min(q.x) && r.x <= p.x.max(q.x) && r.y >= p.y.min(q.y) && r.y <= p.y.max(q.y)
    };
    on(c, d, a, d1) || on(c, d, b, d2) || on(a, b, c, d3) || on(a, b, d, d4)
}

/// Distance between two segments (zero when they intersect).
pub fn segment_segment_distance(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> f64 {
    if segments_intersect(a, b, c, d) {
        return 0.0;
    }
    point_segment_distance(a, c, d)
        .min(point_segment_distance(b, c, d))
        .min(point_segment_distance(c, a, b))
        .min(point_segment_distance(d, a, b))
}

/// Minimum over the segment of the box's signed distance (negative when the segment enters it).
///
/// Outside the box the minimum is the segment-to-boundary distance. Inside, the SDF
/// `max(|x−cx|−hx, |y−cy|−hy)` is piecewise linear and convex along the segment, so its minimum
/// lies at a breakpoint or at an end of the clipped interval: all are evaluated.
pub fn segment_box(a: Vec2, b: Vec2, center: Vec2, half_extents: Vec2) -> f64 {
    let (lo, hi) = (center - half_extents, center + half_extents);
    let Some((t0, t1)) = clip(a, b, lo, hi) else {
        let corners = [lo, Vec2::new(hi.x, lo.y), hi, Vec2::new(lo.x, hi.y)];
        return (0..4)
            .map(|i| segment_segment_distance(a, b, corners[i], corners[(i + 1) % 4]))
            .fold(f64::INFINITY, f64::min);
    };
    let d = b - a;
    let r = a - center;
    let mut ts = vec![t0, t1];
    // |x(t) - cx| and |y(t) - cy| kinks.
    if d.x != 0.0 {
        ts.push(-r.x / d.x);
    }
    if d.y != 0.0 {
        ts.push(-r.y / d.y);
    }
    // Crossings of the two face distances: ±(r.x + t d.x) − hx = ±(r.y + t d.y) − hy.
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            let den = sx * d.x - sy * d.y;
            if den != 0.0 {
                ts.push((half_extents.x - half_extents.y - sx * r.x + sy * r.y) / den);
            }
        }
    }
    ts.into_iter()
        .filter(|t| *t >= t0 && *t <= t1)
        .map(|t| point_box(a.lerp(b, t), center, half_extents).0)
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(a: Vec2, b: Vec2, c: Vec2, h: Vec2) -> f64 {
        (0..=100_000).map(|i| point_box(a.lerp(b, i as f64 / 100_000.0), c, h).0).fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn matches_dense_sampling() {
        let c = Vec2::new(0.2, -0.1);
        let h = Vec2::new(0.3, 0.15);
        let cases = [
            (Vec2::new(-1.0, 0.5), Vec2::new(1.0, 0.6)),    // passes above
            (Vec2::new(-1.0, -0.1), Vec2::new(1.0, 0.0)),   // goes through
            (Vec2::new(0.1, -0.12), Vec2::new(0.3, -0.05)), // fully inside
            (Vec2::new(0.8, 0.4), Vec2::new(0.9, 0.9)),     // near a corner
            (Vec2::new(-0.5, -1.0), Vec2::new(0.9, 0.9)),   // diagonal through
        ];
        for (a, b) in cases {
            let exact = segment_box(a, b, c, h);
            assert!(exact <= brute(a, b, c, h) + 1e-12, "{a:?} {b:?}");
            assert!((exact - brute(a, b, c, h)).abs() < 1e-4, "{a:?} {b:?}: {exact} vs {}", brute(a, b, c, h));
        }
    }

    #[test]
    fn rounded_box_entry() {
        let (c, h) = (Vec2::new(0.0, 0.0), Vec2::new(1.0, 1.0));
        // Along x into the face grown by 0.5: enters at x = -1.5.
        let t = segment_box_entry(Vec2::new(-3.0, 0.0), Vec2::new(1.0, 0.0), c, h, 0.5).unwrap();
        assert!((t - 0.375).abs() < 1e-15);
        // Towards a corner: enters the corner disc.
        let a = Vec2::new(-3.0, -3.0);
        let t = segment_box_entry(a, Vec2::new(0.0, 0.0), c, h, 0.5).unwrap();
        let p = a.lerp(Vec2::new(0.0, 0.0), t);
        assert!((point_box(p, c, h).0 - 0.5).abs() < 1e-12);
        // Misses the rounded corner although it would hit the square-cornered grown box.
        assert_eq!(segment_box_entry(Vec2::new(-1.45, -3.0), Vec2::new(-3.0, -1.45), c, h, 0.5), None);
    }

    #[test]
    fn segment_segment() {
        let z = Vec2::new(0.0, 0.0);
        assert_eq!(segment_segment_distance(z, Vec2::new(1.0, 1.0), Vec2::new(0.0, 1.0), Vec2::new(1.0, 0.0)), 0.0);
        let d = segment_segment_distance(z, Vec2::new(1.0, 0.0), Vec2::new(0.5, 0.5), Vec2::new(0.5, 2.0));
        assert!((d - 0.5).abs() < 1e-15);
    }
}
