//! Signed distance from a point to an axis-aligned box, with its gradient.

use crate::Vec2;

fn sign(v: f64) -> f64 {
    if v < 0.0 { -1.0 } else { 1.0 }
}

/// Signed distance from `p` to the box (negative inside) and its gradient.
///
/// Outside, the gradient points from the nearest box point to `p`; inside, along the axis of the
/// nearest face (the SDF is not differentiable on the medial axis; there the x face wins).
#[inline]
pub fn point_box(p: Vec2, center: Vec2, half_extents: Vec2) -> (f64, Vec2) {
    let rel = p - center;
    let q = rel.abs() - half_extents;
    let (sx, sy) = (sign(rel.x), sign(rel.y));
    if q.x > 0.0 || q.y > 0.0 {
        let o = q.max(Vec2::default());
        let n = o.norm();
        (n, Vec2::new(o.x * sx / n, o.y * sy / n))
    } else if q.x >= q.y {
        (q.x, Vec2::new(sx, 0.0))
    } else {
        (q.y, Vec2::new(0.0, sy))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faces_corner_and_inside() {
        let c = Vec2::new(0.0, 0.0);
        let h = Vec2::new(1.0, 0.5);
        assert_eq!(point_box(Vec2::new(2.0, 0.0), c, h), (1.0, Vec2::new(1.0, 0.0)));
        let (d, g) = point_box(Vec2::new(4.0, 4.5), c, h);
        assert!((d - 5.0).abs() < 1e-15 && (g.x - 0.6).abs() < 1e-15 && (g.y - 0.8).abs() < 1e-15);
        let (d, g) = point_box(Vec2::new(0.1, -0.4), c, h);
        assert!((d + 0.1).abs() < 1e-15 && g == Vec2::new(0.0, -1.0));
    }
}
