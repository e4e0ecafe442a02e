//! The error type of `tmpd-topo`.

use tmpd_geom::Vec2;

/// Everything that can go wrong in `tmpd-topo`.
#[derive(Debug, thiserror::Error)]
pub enum TopoError {
    /// The path has no points.
    #[error("the path has no points")]
    EmptyPath,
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
    /// The scene could not be triangulated (e.g. non-finite coordinates).
    #[error("cannot triangulate the scene: {0}")]
    Triangulation(String),
}

fn where_(obstacle: Option<usize>) -> String {
    match obstacle {
        Some(i) => format!("inside obstacle {i}"),
        None => "outside the scene bounds".to_string(),
    }
}
