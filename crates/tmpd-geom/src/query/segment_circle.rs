//! Exact minimum signed distance between a segment and a circle.

use crate::Vec2;

/// Closest point of segment `a`–`b` to `p`, as the parameter `t ∈ [0, 1]`.
pub fn closest_param(a: Vec2, b: Vec2, p: Vec2) -> f64 {
    let d = b - a;
    let l2 = d.norm2();
    if l2 == 0.0 { 0.0 } else { ((p - a).dot(d) / l2).clamp(0.0, 1.0) }
}

/// Distance from `p` to the segment `a`–`b`.
pub fn point_segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    a.lerp(b, closest_param(a, b, p)).dist(p)
}

/// Minimum over the segment of the circle's signed distance (negative when the segment enters it).
pub fn segment_circle(a: Vec2, b: Vec2, center: Vec2, radius: f64) -> f64 {
    point_segment_distance(center, a, b) - radius
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passing_by_and_through() {
        let c = Vec2::new(0.0, 1.0);
        assert!((segment_circle(Vec2::new(-1.0, 0.0), Vec2::new(1.0, 0.0), c, 0.5) - 0.5).abs() < 1e-15);
        assert!((segment_circle(Vec2::new(-1.0, 1.0), Vec2::new(1.0, 1.0), c, 0.5) + 0.5).abs() < 1e-15);
        // Closest point is an endpoint.
        assert!((segment_circle(Vec2::new(2.0, 1.0), Vec2::new(3.0, 1.0), c, 0.5) - 1.5).abs() < 1e-15);
        // Degenerate segment.
        assert!((segment_circle(Vec2::new(0.0, 3.0), Vec2::new(0.0, 3.0), c, 0.5) - 1.5).abs() < 1e-15);
    }
}

/// First parameter `t ∈ [0, 1]` where the segment `a + t (b − a)` enters the closed disc of
/// `radius` around `center` (`Some(0)` when `a` is inside), or `None` if it never does.
pub fn segment_circle_entry(a: Vec2, b: Vec2, center: Vec2, radius: f64) -> Option<f64> {
    let (d, f) = (b - a, a - center);
    let c = f.norm2() - radius * radius;
    if c <= 0.0 {
        return Some(0.0);
    }
    let (qa, qb) = (d.norm2(), f.dot(d));
    let disc = qb * qb - qa * c;
    if qa == 0.0 || disc < 0.0 || qb >= 0.0 {
        return None;
    }
    // Smaller root of qa t² + 2 qb t + c = 0, in the cancellation-free form.
    let t = c / (-qb + disc.sqrt());
    (t <= 1.0).then_some(t)
}

#[cfg(test)]
mod entry_tests {
    use super::*;

    #[test]
    fn entry_points() {
        let c = Vec2::new(0.0, 0.0);
        let t = segment_circle_entry(Vec2::new(-2.0, 0.0), Vec2::new(2.0, 0.0), c, 1.0).unwrap();
        assert!((t - 0.25).abs() < 1e-15);
        assert_eq!(segment_circle_entry(Vec2::new(0.5, 0.0), Vec2::new(2.0, 0.0), c, 1.0), Some(0.0));
        assert_eq!(segment_circle_entry(Vec2::new(-2.0, 1.5), Vec2::new(2.0, 1.5), c, 1.0), None);
        assert_eq!(segment_circle_entry(Vec2::new(-3.0, 0.0), Vec2::new(-2.0, 0.0), c, 1.0), None);
        assert_eq!(segment_circle_entry(Vec2::new(2.0, 0.0), Vec2::new(3.0, 0.0), c, 1.0), None);
    }
}
