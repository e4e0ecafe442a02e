//! Polygonising a scene: each obstacle becomes a convex *walking polygon* slightly inside it, the
//! bounds a rectangle slightly outside them, and each walking vertex remembers where on the
//! obstacle a tether bending there is drawn.
//!
//! Inputs are checked here, before the triangulator sees them: a NaN or infinite size would
//! otherwise ask for an unbounded number of circle vertices, and a size that rounds to a point
//! would give a polygon that encloses nothing.

use super::orient;
use crate::TopoError;
use serde::{Deserialize, Serialize};
use tmpd_geom::{Bounds, Shape, Vec2};

/// How obstacles are turned into polygons.
///
/// The taut tether bends at the polygon vertices *pushed back onto the obstacle* (a circle's n-gon
/// vertices moved out to radius `r`, a box's true corners), so every bend lies on the obstacle and a
/// chord between two bends on a circle dips into it by at most `sagitta`. With `depth ≥ 2·sagitta`
/// those chords stay outside the walking polygons, so a taut tether is itself a valid input path
/// (the taut tether of a taut tether is itself).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FreeSpaceConfig {
    /// Maximum depth of a taut chord inside a circle (the arc's chord error).
    pub sagitta: f64,
    /// How far inside each obstacle its walking polygon lies.
    pub depth: f64,
    /// The bounds are grown by this fraction of the scene size, so points on them count as inside.
    pub bounds_margin: f64,
}

impl Default for FreeSpaceConfig {
    fn default() -> Self {
        Self { sagitta: 4e-5, depth: 8.5e-5, bounds_margin: 1e-9 }
    }
}

impl FreeSpaceConfig {
    /// Checks every field: a finite positive sagitta (zero would need infinitely many circle
    /// vertices), a finite non-negative depth and bounds margin.
    pub(crate) fn validate(&self) -> Result<(), TopoError> {
        let check = |field, value: f64, ok: bool, expected| {
            if value.is_finite() && ok { Ok(()) } else { Err(TopoError::InvalidConfig { field, value, expected }) }
        };
        check("sagitta", self.sagitta, self.sagitta > 0.0, "finite and > 0")?;
        check("depth", self.depth, self.depth >= 0.0, "finite and >= 0")?;
        check("bounds_margin", self.bounds_margin, self.bounds_margin >= 0.0, "finite and >= 0")
    }
}

/// How deep a path may dip into an obstacle and still be accepted: the tether model's own chord
/// tolerance (`FreeSpaceConfig::sagitta`, with a margin), so a taut tether is a valid path.
pub const PATH_TOLERANCE: f64 = 5e-5;

/// The most vertices one circle's polygon may have. At the default sagitta this admits circles of
/// radius up to about 3·10⁴; a larger one (or a sagitta tiny against the radius) is an error rather
/// than a triangulation that exhausts memory.
pub(crate) const MAX_POLYGON_VERTICES: usize = 1 << 16;

/// The bounds grown by `cfg.bounds_margin` of the scene size, counter-clockwise.
pub(super) fn bounds_ring(bounds: &Bounds, cfg: &FreeSpaceConfig) -> Result<Vec<Vec2>, TopoError> {
    let Bounds { min, max } = *bounds;
    if !min.is_finite() || !max.is_finite() || min.x >= max.x || min.y >= max.y {
        return Err(TopoError::InvalidBounds { min, max });
    }
    let size = bounds.size();
    let margin = cfg.bounds_margin * size.x.max(size.y);
    let (lo, hi) = (min - Vec2::new(margin, margin), max + Vec2::new(margin, margin));
    Ok(vec![lo, Vec2::new(hi.x, lo.y), hi, Vec2::new(lo.x, hi.y)])
}

/// Obstacle `obstacle`'s walking polygon (counter-clockwise, strictly convex) and, per vertex,
/// where a tether bending there is drawn (the vertex pushed back onto the obstacle).
pub(super) fn polygon(
    shape: &Shape,
    cfg: &FreeSpaceConfig,
    obstacle: usize,
) -> Result<(Vec<Vec2>, Vec<Vec2>), TopoError> {
    let (walk, drawn): (Vec<Vec2>, Vec<Vec2>) = match *shape {
        Shape::Circle { center, radius } => {
            if !(center.is_finite() && radius.is_finite()) {
                return Err(TopoError::NonFiniteObstacle { obstacle });
            }
            if radius <= 0.0 {
                return Err(TopoError::DegenerateObstacle { obstacle });
            }
            // n-gon whose chords deviate from the circle by at most the sagitta.
            let half_angle = (1.0 - (cfg.sagitta / radius).min(1.0)).acos();
            let sides = (std::f64::consts::PI / half_angle).ceil();
            if sides > MAX_POLYGON_VERTICES as f64 {
                let vertices = if sides.is_finite() { sides as usize } else { usize::MAX };
                return Err(TopoError::PolygonTooFine { obstacle, vertices, limit: MAX_POLYGON_VERTICES });
            }
            let n = (sides as usize).max(8);
            let r_in = (radius - cfg.depth).max(radius * 0.5);
            let dirs = (0..n).map(|k| {
                let t = std::f64::consts::TAU * k as f64 / n as f64;
                Vec2::new(t.cos(), t.sin())
            });
            dirs.map(|d| (center + d * r_in, center + d * radius)).unzip()
        }
        Shape::Box { center, half_extents: h } => {
            if !(center.is_finite() && h.is_finite()) {
                return Err(TopoError::NonFiniteObstacle { obstacle });
            }
            if h.x <= 0.0 || h.y <= 0.0 {
                return Err(TopoError::DegenerateObstacle { obstacle });
            }
            let h_in = Vec2::new((h.x - cfg.depth).max(h.x * 0.5), (h.y - cfg.depth).max(h.y * 0.5));
            [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                .into_iter()
                .map(|(sx, sy)| (center + Vec2::new(sx * h_in.x, sy * h_in.y), center + Vec2::new(sx * h.x, sy * h.y)))
                .unzip()
        }
    };
    // A size far below the centre's precision rounds the vertices together: such a polygon
    // encloses nothing, so the obstacle would block nothing while still counting in windings.
    let n = walk.len();
    if !(0..n).all(|i| orient(walk[i], walk[(i + 1) % n], walk[(i + 2) % n]) > 0.0) {
        return Err(TopoError::DegenerateObstacle { obstacle });
    }
    Ok((walk, drawn))
}

/// Whether `p` lies strictly inside the counter-clockwise convex polygon `poly`.
pub(super) fn inside_convex(poly: &[Vec2], p: Vec2) -> bool {
    (0..poly.len()).all(|i| orient(poly[i], poly[(i + 1) % poly.len()], p) > 0.0)
}
