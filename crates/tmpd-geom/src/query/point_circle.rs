//! Signed distance from a point to a circle, with its gradient.

use crate::Vec2;

/// Signed distance from `p` to the circle (negative inside) and its gradient (unit outward normal).
#[inline]
pub fn point_circle(p: Vec2, center: Vec2, radius: f64) -> (f64, Vec2) {
    let d = p - center;
    let n = d.norm();
    // At the centre every direction is a steepest ascent; pick +x deterministically.
    let grad = if n > 0.0 { d * (1.0 / n) } else { Vec2::new(1.0, 0.0) };
    (n - radius, grad)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outside_inside_and_centre() {
        let c = Vec2::new(1.0, 2.0);
        let (d, g) = point_circle(Vec2::new(4.0, 6.0), c, 1.0);
        assert!((d - 4.0).abs() < 1e-15);
        assert!((g.x - 0.6).abs() < 1e-15 && (g.y - 0.8).abs() < 1e-15);
        let (d, _) = point_circle(Vec2::new(1.5, 2.0), c, 1.0);
        assert!((d + 0.5).abs() < 1e-15);
        let (d, g) = point_circle(c, c, 1.0);
        assert_eq!((d, g), (-1.0, Vec2::new(1.0, 0.0)));
    }
}
