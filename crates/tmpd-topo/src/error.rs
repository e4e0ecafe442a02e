//! The error type of `tmpd-topo`.

use tmpd_geom::Vec2;

/// Everything that can go wrong in `tmpd-topo`.
#[derive(Debug, thiserror::Error)]
pub enum TopoError {
    /// The path has no points.
    #[error("the path has no points")]
    EmptyPath,
    /// A point of a path has a NaN or infinite coordinate.
    #[error("point ({x}, {y}) is not finite", x = point.x, y = point.y)]
    NonFinitePoint {
        /// The point.
        point: Vec2,
    },
    /// A point is inside an obstacle or outside the bounds.
    #[error("point ({x}, {y}) is {}", where_(*obstacle), x = point.x, y = point.y)]
    PointBlocked {
        /// The point.
        point: Vec2,
        /// The obstacle containing it; `None` when it lies outside the bounds.
        obstacle: Option<usize>,
    },
    /// A segment of the path enters an obstacle or leaves the bounds.
    #[error("path segment {segment} enters {}", match obstacle { Some(i) => format!("obstacle {i}"), None => "the outside of the bounds".to_string() })]
    SegmentBlocked {
        /// Index of the segment (from point `segment` to `segment + 1` of the appended polyline).
        segment: usize,
        /// The obstacle it enters; `None` when it leaves the bounds.
        obstacle: Option<usize>,
    },
    /// A segment passes exactly through an obstacle vertex (it touches the obstacle).
    #[error("path segment {segment} passes exactly through an obstacle vertex")]
    Degenerate {
        /// Index of the segment.
        segment: usize,
    },
    /// The walk of a segment crossed more triangles than the triangulation has: its start was not
    /// in the triangle it was walked from.
    #[error("the walk of path segment {segment} did not reach its end (its start is not in the given triangle)")]
    WalkLost {
        /// Index of the segment.
        segment: usize,
    },
    /// A [`FreeSpaceConfig`](crate::FreeSpaceConfig) field is NaN, infinite or out of its range.
    #[error("free-space setting `{field}` = {value} is out of range ({expected})")]
    InvalidConfig {
        /// The field's name.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The range it must lie in.
        expected: &'static str,
    },
    /// The scene bounds are not finite, or `min` is not below `max` in both coordinates.
    #[error("scene bounds min ({}, {}) / max ({}, {}) do not span a finite area", min.x, min.y, max.x, max.y)]
    InvalidBounds {
        /// Lower-left corner.
        min: Vec2,
        /// Upper-right corner.
        max: Vec2,
    },
    /// An obstacle's centre or size has a NaN or infinite coordinate.
    #[error("obstacle {obstacle} has a non-finite centre or size")]
    NonFiniteObstacle {
        /// Index of the obstacle.
        obstacle: usize,
    },
    /// An obstacle has a non-positive size, or is too small for its polygon to be convex at `f64`
    /// precision.
    #[error("obstacle {obstacle} is degenerate (non-positive size, or too small to polygonise)")]
    DegenerateObstacle {
        /// Index of the obstacle.
        obstacle: usize,
    },
    /// A circle would need more polygon vertices than allowed at the configured sagitta.
    #[error("obstacle {obstacle} needs {vertices} polygon vertices (at most {limit}): it is too large for the sagitta")]
    PolygonTooFine {
        /// Index of the obstacle.
        obstacle: usize,
        /// Vertices its polygon would need (`usize::MAX` when unbounded).
        vertices: usize,
        /// The most allowed.
        limit: usize,
    },
    /// The triangulator cannot represent a polygon vertex: a coordinate's magnitude is too large
    /// or a nonzero one too small (see `spade`'s `MIN_ALLOWED_VALUE` / `MAX_ALLOWED_VALUE`).
    #[error("the triangulator refused vertex ({x}, {y}) of {}", ring(*obstacle), x = point.x, y = point.y)]
    CoordinateOutOfRange {
        /// The vertex.
        point: Vec2,
        /// The obstacle whose polygon it belongs to; `None` for the bounds.
        obstacle: Option<usize>,
    },
    /// The triangulator did not insert an edge of a polygon as a constraint (a defensive check:
    /// spade reports no such case for the polygons we build, but a silent gap would break the keys).
    #[error("the triangulator refused edge {edge} of {}", ring(*obstacle))]
    ConstraintRefused {
        /// Index of the edge in its polygon (from vertex `edge` to `edge + 1`).
        edge: usize,
        /// The obstacle whose polygon it belongs to; `None` for the bounds.
        obstacle: Option<usize>,
    },
}

fn where_(obstacle: Option<usize>) -> String {
    match obstacle {
        Some(i) => format!("inside obstacle {i}"),
        None => "outside the scene bounds".to_string(),
    }
}

fn ring(obstacle: Option<usize>) -> String {
    match obstacle {
        Some(i) => format!("the polygon of obstacle {i}"),
        None => "the bounds".to_string(),
    }
}
