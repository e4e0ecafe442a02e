//! Exact distance queries, one file per shape pair, dispatched by [`Shape`].

mod point_box;
mod point_circle;
mod segment_box;
mod segment_circle;
mod tangent;

pub use point_box::point_box;
pub use point_circle::point_circle;
pub use segment_box::{segment_box, segment_box_entry, segment_segment_distance};
pub use segment_circle::{closest_param, point_segment_distance, segment_circle, segment_circle_entry};
pub use tangent::{SmallHull, bitangent, convex_meeting};

use crate::{Shape, Vec2};

impl Shape {
    /// Signed distance from `p` (negative inside), with the shape inflated by `inflate`.
    pub fn sdf(&self, p: Vec2, inflate: f64) -> f64 {
        self.sdf_grad(p, inflate).0
    }

    /// Signed distance and its analytic gradient, with the shape inflated by `inflate`.
    #[inline]
    pub fn sdf_grad(&self, p: Vec2, inflate: f64) -> (f64, Vec2) {
        let (d, g) = match *self {
            Shape::Circle { center, radius } => point_circle(p, center, radius),
            Shape::Box { center, half_extents } => point_box(p, center, half_extents),
        };
        (d - inflate, g)
    }

    /// First parameter `t ∈ [0, 1]` where the segment `a + t (b − a)` enters the shape inflated by
    /// `inflate` (`Some(0)` if `a` is inside), `None` if it never does (exact).
    pub fn segment_entry(&self, a: Vec2, b: Vec2, inflate: f64) -> Option<f64> {
        match *self {
            Shape::Circle { center, radius } => segment_circle_entry(a, b, center, radius + inflate),
            Shape::Box { center, half_extents } => segment_box_entry(a, b, center, half_extents, inflate),
        }
    }

    /// Exact minimum of the signed distance over the segment `a`–`b` (negative if it enters the shape).
    pub fn segment_sdf(&self, a: Vec2, b: Vec2, inflate: f64) -> f64 {
        let d = match *self {
            Shape::Circle { center, radius } => segment_circle(a, b, center, radius),
            Shape::Box { center, half_extents } => segment_box(a, b, center, half_extents),
        };
        d - inflate
    }
}
