//! Cable–obstacle contacts: the obstacles near a segment and the closest point of a segment.

use tmpd_geom::query::closest_param;
use tmpd_geom::{ObstacleGrid, Scene, Shape, Vec2};

/// The obstacles near a cable segment: a segment no longer than `max_segment` whose midpoint
/// lies in a grid cell can only come within `contact` of the obstacles listed there (the grid's
/// reach is half the segment plus `contact`). Longer segments (a cable pulled hard) are checked
/// against every obstacle.
#[derive(Clone)]
pub(crate) struct NearObstacles {
    shapes: Vec<Shape>,
    /// Every obstacle index (for long segments).
    all: Vec<u32>,
    max_segment: f64,
    grid: ObstacleGrid,
}

impl NearObstacles {
    /// `contact`: the distance within which obstacles matter.
    pub(crate) fn new(scene: &Scene, max_segment: f64, contact: f64) -> Self {
        let reach = 0.5 * max_segment + contact;
        let shapes: Vec<Shape> = scene.obstacles.iter().map(|o| o.shape).collect();
        Self {
            all: (0..shapes.len() as u32).collect(),
            shapes,
            max_segment,
            grid: ObstacleGrid::new(scene, reach, 64, reach),
        }
    }

    /// The obstacles that may come within `contact` of the segment `a`–`b`.
    pub(crate) fn near(&self, a: Vec2, b: Vec2) -> impl Iterator<Item = &Shape> {
        let ids: &[u32] = if (b - a).norm2() > self.max_segment * self.max_segment {
            &self.all
        } else {
            self.grid.near(a.lerp(b, 0.5))
        };
        ids.iter().map(|&k| &self.shapes[k as usize])
    }
}

/// The point of segment `a`–`b` closest to `shape` (deepest inside it when they overlap): its
/// parameter `t`, signed distance and the outward normal there.
pub(crate) fn closest_on_segment(shape: &Shape, a: Vec2, b: Vec2) -> (f64, f64, Vec2) {
    let at = |t: f64| {
        let (d, n) = shape.sdf_grad(a.lerp(b, t), 0.0);
        (t, d, n)
    };
    match *shape {
        Shape::Circle { center, .. } => at(closest_param(a, b, center)),
        // The distance to a convex set is convex along the segment; its minimum lies at an endpoint
        // or at the segment point closest to a corner (a segment–edge minimum in the interior of
        // both needs them parallel, where an endpoint is as close).
        Shape::Box { center, half_extents: h } => {
            let corners = [
                center + Vec2::new(h.x, h.y),
                center + Vec2::new(-h.x, h.y),
                center + Vec2::new(h.x, -h.y),
                center + Vec2::new(-h.x, -h.y),
            ];
            let mut best = at(0.0);
            for t in std::iter::once(1.0).chain(corners.iter().map(|&c| closest_param(a, b, c))) {
                let c = at(t);
                if c.1 < best.1 {
                    best = c;
                }
            }
            best
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_point_matches_the_exact_segment_distance() {
        let shapes = [
            Shape::Circle { center: Vec2::new(0.1, 0.2), radius: 0.1 },
            Shape::Box { center: Vec2::new(-0.2, 0.1), half_extents: Vec2::new(0.1, 0.05) },
        ];
        let mut k = 0u64;
        for s in &shapes {
            for i in 0..400 {
                k = k.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let f = |shift: u32| ((k >> shift) & 0xffff) as f64 / 65535.0 * 0.8 - 0.4;
                let a = Vec2::new(f(0), f(16));
                let b = a + Vec2::new(f(32), f(48)) * 0.1;
                let (t, d, _) = closest_on_segment(s, a, b);
                let exact = s.segment_sdf(a, b, 0.0);
                assert!((0.0..=1.0).contains(&t));
                if exact >= 0.0 {
                    assert!((d - exact).abs() < 1e-9, "case {i}: {d} vs {exact}");
                } else {
                    assert!(d < 0.0, "case {i}: an overlapping segment must report a point inside");
                }
            }
        }
    }
}
