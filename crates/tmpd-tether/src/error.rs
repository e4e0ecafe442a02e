//! The error type of `tmpd-tether`.

use tmpd_geom::Vec2;

/// Everything that can go wrong in `tmpd-tether`.
#[derive(Debug, thiserror::Error)]
pub enum TetherError {
    /// A configuration field is out of range.
    #[error("cable config field '{field}' {why}")]
    Config {
        /// The field.
        field: &'static str,
        /// What is wrong.
        why: String,
    },
    /// A point the cable must hold lies inside an obstacle (within the cable radius) or outside.
    #[error("{what} ({x}, {y}) is not free by the cable radius", x = point.x, y = point.y)]
    Blocked {
        /// Which point.
        what: &'static str,
        /// Where.
        point: Vec2,
    },
    /// The path has fewer than two points.
    #[error("the path needs at least two points")]
    EmptyPath,
    /// A path point is NaN or infinite.
    #[error("path point {index} is not finite")]
    NotFinite {
        /// Its index.
        index: usize,
    },
    /// A path does not start where the cable's end is.
    #[error("the path starts at ({}, {}) but the robot is at ({}, {})", start.x, start.y, end.x, end.y)]
    Discontinuous {
        /// The robot end.
        end: Vec2,
        /// The path's first point.
        start: Vec2,
    },
    /// The path is not valid in the scene's free space (tether model).
    #[error(transparent)]
    Topology(tmpd_topo::TopoError),
}
