//! The error type of `tmpd-geom`.

use crate::Vec2;

/// Everything that can go wrong in `tmpd-geom`. Field paths look like `obstacles[3].radius`.
#[derive(Debug, thiserror::Error)]
pub enum GeomError {
    /// The text is not valid JSON.
    #[error("invalid JSON at line {line}, column {column}: {message}")]
    Json {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// A field is missing, unknown, of the wrong type, or out of range.
    #[error("{field}: {message}")]
    Field {
        /// Path of the offending field, e.g. `obstacles[3].radius`.
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// A path has no points.
    #[error("the path has no points")]
    EmptyPath,
    /// No point of the scene keeps a robot of this radius clear of the obstacles and bounds.
    #[error("a robot of radius {robot_radius} has no free space on this scene")]
    NoFreeSpace {
        /// The robot radius.
        robot_radius: f64,
    },
    /// A path point lies outside the scene bounds.
    #[error("path point {index} ({x}, {y}) lies outside the scene bounds", x = point.x, y = point.y)]
    OutOfBounds {
        /// Index of the point.
        index: usize,
        /// The point.
        point: Vec2,
    },
    /// A path segment passes through (or too close to) an obstacle.
    #[error("path segment {segment} (points {segment}-{next}) passes through obstacle {obstacle} (clearance {clearance:.6})", next = segment + 1)]
    Collision {
        /// Index of the segment (from point `segment` to `segment + 1`).
        segment: usize,
        /// Index of the obstacle in scene order.
        obstacle: usize,
        /// Signed clearance of the segment from the (inflated) obstacle.
        clearance: f64,
    },
    /// An unknown base map name.
    #[error("unknown base map '{name}' (known: dense2d, simple2d, narrow_passage_dense2d)")]
    UnknownMap {
        /// The name asked for.
        name: String,
    },
    /// Rejection sampling found no valid sample.
    #[error("no valid {what} found after {tries} tries")]
    NoSample {
        /// What was being sampled.
        what: &'static str,
        /// How many tries were made.
        tries: usize,
    },
}

impl From<serde_json::Error> for GeomError {
    fn from(e: serde_json::Error) -> Self {
        GeomError::Json { line: e.line(), column: e.column(), message: e.to_string() }
    }
}

/// Shorthand for a field error.
pub(crate) fn field_err(field: impl Into<String>, message: impl Into<String>) -> GeomError {
    GeomError::Field { field: field.into(), message: message.into() }
}
