//! The workspace: rectangular bounds and a list of circle and box obstacles.

use crate::Vec2;
use crate::error::{GeomError, field_err};
use crate::json::{Obj, vec2};
use serde_json::{Value, json};

/// A geometric primitive obstacle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// A disc.
    Circle {
        /// Centre.
        center: Vec2,
        /// Radius (> 0).
        radius: f64,
    },
    /// An axis-aligned box.
    Box {
        /// Centre.
        center: Vec2,
        /// Half side lengths (> 0).
        half_extents: Vec2,
    },
}

impl Shape {
    /// The shape's centre (the reference point of its winding number).
    pub fn center(&self) -> Vec2 {
        match *self {
            Shape::Circle { center, .. } | Shape::Box { center, .. } => center,
        }
    }

    /// Axis-aligned bounding box `(min, max)`.
    pub fn aabb(&self) -> (Vec2, Vec2) {
        let h = match *self {
            Shape::Circle { radius, .. } => Vec2::new(radius, radius),
            Shape::Box { half_extents, .. } => half_extents,
        };
        (self.center() - h, self.center() + h)
    }
}

/// One obstacle of a scene: its shape and whether it came from the base map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obstacle {
    /// The geometry.
    pub shape: Shape,
    /// `Some(true)` for obstacles of the base map, `Some(false)` for added ones, `None` if unknown.
    pub fixed: Option<bool>,
}

impl Obstacle {
    /// A circle obstacle.
    pub fn circle(center: Vec2, radius: f64) -> Self {
        Self { shape: Shape::Circle { center, radius }, fixed: None }
    }
    /// An axis-aligned box obstacle.
    pub fn rect(center: Vec2, half_extents: Vec2) -> Self {
        Self { shape: Shape::Box { center, half_extents }, fixed: None }
    }
    /// The same obstacle with its `fixed` flag set.
    pub fn with_fixed(self, fixed: bool) -> Self {
        Self { fixed: Some(fixed), ..self }
    }
}

/// Axis-aligned rectangular bounds of the workspace.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// Lower-left corner.
    pub min: Vec2,
    /// Upper-right corner.
    pub max: Vec2,
}

impl Bounds {
    /// Whether `p` lies in the bounds shrunk by `margin` on every side.
    pub fn contains(&self, p: Vec2, margin: f64) -> bool {
        p.x >= self.min.x + margin
            && p.x <= self.max.x - margin
            && p.y >= self.min.y + margin
            && p.y <= self.max.y - margin
    }
    /// Width and height.
    pub fn size(&self) -> Vec2 {
        self.max - self.min
    }
    /// The square `[-half, half]²` (the benchmark maps' workspace is `square(1.0)`).
    pub fn square(half: f64) -> Self {
        Self { min: Vec2::new(-half, -half), max: Vec2::new(half, half) }
    }
}

/// A bounded 2D workspace of circles and boxes.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Workspace bounds.
    pub bounds: Bounds,
    /// Obstacles, in file order (winding vectors use this order).
    pub obstacles: Vec<Obstacle>,
    /// Optional name (base maps carry one).
    pub name: Option<String>,
    /// Optional free-text provenance.
    pub source: Option<String>,
}

impl Scene {
    /// A scene built in code, without name or source. Not validated: files go through
    /// [`Scene::from_json_str`], which is.
    pub fn new(bounds: Bounds, obstacles: Vec<Obstacle>) -> Self {
        Self { bounds, obstacles, name: None, source: None }
    }

    /// Parses and validates a scene from JSON text (see the design's scene format).
    pub fn from_json_str(text: &str) -> Result<Self, GeomError> {
        let v: Value = serde_json::from_str(text)?;
        Self::from_json_value(&v)
    }

    /// Validates a scene given as a JSON value.
    pub fn from_json_value(v: &Value) -> Result<Self, GeomError> {
        let top = Obj::new(v, "", &["bounds", "obstacles", "name", "source"])?;
        let b = Obj::new(top.get("bounds")?, "bounds", &["min", "max"])?;
        let bounds = Bounds { min: b.vec2("min")?, max: b.vec2("max")? };
        if !(bounds.min.x < bounds.max.x && bounds.min.y < bounds.max.y) {
            return Err(field_err("bounds", "min must be below max in both coordinates"));
        }
        let mut obstacles = Vec::new();
        for (i, o) in top.array("obstacles")?.iter().enumerate() {
            obstacles.push(parse_obstacle(o, &format!("obstacles[{i}]"), &bounds)?);
        }
        Ok(Scene { bounds, obstacles, name: top.opt_string("name")?, source: top.opt_string("source")? })
    }

    /// The scene as a JSON value in the design's format.
    pub fn to_json_value(&self) -> Value {
        let obstacles: Vec<Value> = self
            .obstacles
            .iter()
            .map(|o| {
                let mut v = match o.shape {
                    Shape::Circle { center, radius } => {
                        json!({"type": "circle", "center": [center.x, center.y], "radius": radius})
                    }
                    Shape::Box { center, half_extents } => json!({"type": "box", "center": [center.x, center.y],
                        "half_extents": [half_extents.x, half_extents.y]}),
                };
                if let (Some(f), Some(m)) = (o.fixed, v.as_object_mut()) {
                    m.insert("fixed".into(), Value::Bool(f));
                }
                v
            })
            .collect();
        let mut v = json!({
            "bounds": {"min": [self.bounds.min.x, self.bounds.min.y], "max": [self.bounds.max.x, self.bounds.max.y]},
            "obstacles": obstacles,
        });
        if let Some(m) = v.as_object_mut() {
            for (k, s) in [("name", &self.name), ("source", &self.source)] {
                if let Some(s) = s {
                    m.insert(k.into(), Value::String(s.clone()));
                }
            }
        }
        v
    }

    /// The scene as JSON text, one obstacle per line.
    pub fn to_json_string(&self) -> String {
        let v = self.to_json_value();
        let compact = |v: &Value| serde_json::to_string(v).unwrap_or_default();
        let mut s = String::from("{\n");
        for (k, x) in v.as_object().into_iter().flatten() {
            if k == "obstacles" {
                let items: Vec<String> =
                    x.as_array().into_iter().flatten().map(|o| format!("    {}", compact(o))).collect();
                s += &format!("  \"obstacles\": [\n{}\n  ],\n", items.join(",\n"));
            } else {
                s += &format!("  {}: {},\n", compact(&Value::String(k.clone())), compact(x));
            }
        }
        s.truncate(s.len() - 2);
        s + "\n}"
    }

    /// Signed distance to the nearest obstacle inflated by `inflate`, with that obstacle's index
    /// (`+∞` and `None` for an empty scene).
    pub fn sdf(&self, p: Vec2, inflate: f64) -> (f64, Option<usize>) {
        let mut best = (f64::INFINITY, None);
        for (i, o) in self.obstacles.iter().enumerate() {
            let d = o.shape.sdf(p, inflate);
            if d < best.0 {
                best = (d, Some(i));
            }
        }
        best
    }

    /// Signed distance to the nearest inflated obstacle and its analytic gradient.
    pub fn sdf_grad(&self, p: Vec2, inflate: f64) -> (f64, Vec2) {
        self.obstacles
            .iter()
            .map(|o| o.shape.sdf_grad(p, inflate))
            .fold((f64::INFINITY, Vec2::default()), |a, b| if b.0 < a.0 { b } else { a })
    }

    /// Exact minimum signed distance of the segment `a`–`b` to the inflated obstacles, with the
    /// obstacle attaining it.
    pub fn segment_sdf(&self, a: Vec2, b: Vec2, inflate: f64) -> (f64, Option<usize>) {
        let mut best = (f64::INFINITY, None);
        for (i, o) in self.obstacles.iter().enumerate() {
            let (lo, hi) = o.shape.aabb();
            // Cheap reject: the segment's box is farther than the current best from the obstacle's box.
            let gap = Vec2::new(
                (lo.x - a.x.max(b.x)).max(a.x.min(b.x) - hi.x).max(0.0),
                (lo.y - a.y.max(b.y)).max(a.y.min(b.y) - hi.y).max(0.0),
            )
            .norm();
            if gap - inflate >= best.0 {
                continue;
            }
            let d = o.shape.segment_sdf(a, b, inflate);
            if d < best.0 {
                best = (d, Some(i));
            }
        }
        best
    }

    /// Whether a robot of radius `radius` at `p` is inside the bounds and clear of every obstacle.
    pub fn point_is_free(&self, p: Vec2, radius: f64) -> bool {
        self.bounds.contains(p, radius) && self.sdf(p, radius).0 >= 0.0
    }

    /// Whether the straight motion `a`→`b` of a robot of radius `radius` is collision-free (exact).
    pub fn segment_is_free(&self, a: Vec2, b: Vec2, radius: f64) -> bool {
        self.segment_clearance(a, b, radius) >= 0.0
    }

    /// How far the straight motion `a`→`b` of a robot of radius `radius` keeps clear of every
    /// obstacle ([`Scene::segment_sdf`]: negative where it collides), −∞ where an end is out of
    /// bounds: the motion is free where it is ≥ 0.
    pub fn segment_clearance(&self, a: Vec2, b: Vec2, radius: f64) -> f64 {
        if self.bounds.contains(a, radius) && self.bounds.contains(b, radius) {
            self.segment_sdf(a, b, radius).0
        } else {
            f64::NEG_INFINITY
        }
    }

    /// Checks that a polyline is non-empty, inside the bounds and clear of all obstacles inflated by
    /// `radius` (exact segment tests; a clearance down to `-tolerance` is accepted).
    pub fn check_path(&self, points: &[Vec2], radius: f64, tolerance: f64) -> Result<(), GeomError> {
        if points.is_empty() {
            return Err(GeomError::EmptyPath);
        }
        for (index, &p) in points.iter().enumerate() {
            if !self.bounds.contains(p, radius - tolerance) {
                return Err(GeomError::OutOfBounds { index, point: p });
            }
        }
        let segments: Vec<(Vec2, Vec2)> = if points.len() == 1 {
            vec![(points[0], points[0])]
        } else {
            points.windows(2).map(|w| (w[0], w[1])).collect()
        };
        for (segment, (a, b)) in segments.into_iter().enumerate() {
            if let (d, Some(obstacle)) = self.segment_sdf(a, b, radius)
                && d < -tolerance
            {
                return Err(GeomError::Collision { segment, obstacle, clearance: d });
            }
        }
        Ok(())
    }
}

fn parse_obstacle(v: &Value, path: &str, bounds: &Bounds) -> Result<Obstacle, GeomError> {
    let kind = v
        .get("type")
        .ok_or_else(|| field_err(format!("{path}.type"), "missing field (\"circle\" or \"box\")"))?
        .as_str()
        .ok_or_else(|| field_err(format!("{path}.type"), "expected \"circle\" or \"box\""))?;
    let shape = match kind {
        "circle" => {
            let o = Obj::new(v, path, &["type", "center", "radius", "fixed"])?;
            let radius = o.number("radius")?;
            if radius <= 0.0 {
                return Err(field_err(o.field_path("radius"), format!("must be positive, got {radius}")));
            }
            Shape::Circle { center: o.vec2("center")?, radius }
        }
        "box" => {
            let o = Obj::new(v, path, &["type", "center", "half_extents", "fixed"])?;
            let half_extents = o.vec2("half_extents")?;
            if half_extents.x <= 0.0 || half_extents.y <= 0.0 {
                return Err(field_err(o.field_path("half_extents"), "both half extents must be positive"));
            }
            Shape::Box { center: o.vec2("center")?, half_extents }
        }
        other => {
            return Err(field_err(
                format!("{path}.type"),
                format!("unknown obstacle type '{other}' (expected \"circle\" or \"box\")"),
            ));
        }
    };
    let center = shape.center();
    if !bounds.contains(center, 0.0) {
        return Err(field_err(
            format!("{path}.center"),
            format!("({}, {}) lies outside the scene bounds", center.x, center.y),
        ));
    }
    let fixed = Obj::new(v, path, &["type", "center", "radius", "half_extents", "fixed"])?.opt_bool("fixed")?;
    Ok(Obstacle { shape, fixed })
}

/// Parses a path file `{"points": [[x, y], ...]}` (non-empty, finite, no unknown fields).
pub fn path_from_json_str(text: &str) -> Result<Vec<Vec2>, GeomError> {
    let v: Value = serde_json::from_str(text)?;
    let top = Obj::new(&v, "", &["points"])?;
    let pts = top
        .array("points")?
        .iter()
        .enumerate()
        .map(|(i, p)| vec2(p, &format!("points[{i}]")))
        .collect::<Result<Vec<_>, _>>()?;
    if pts.is_empty() {
        return Err(GeomError::EmptyPath);
    }
    Ok(pts)
}

/// A path as JSON text `{"points": [[x, y], ...]}`.
pub fn path_to_json_string(points: &[Vec2]) -> String {
    let pts: Vec<[f64; 2]> = points.iter().map(|&p| p.into()).collect();
    serde_json::to_string(&json!({ "points": pts })).unwrap_or_default()
}
