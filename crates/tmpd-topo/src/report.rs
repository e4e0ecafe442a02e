//! What `tmpd topo` (and the Python package's `topo`) reports about one path.

use crate::{Barrier, FreeSpace, TetherState, TopoError, is_tangled, max_abs, winding_vector};
use serde::Serialize;
use std::sync::Arc;
use tmpd_geom::{Vec2, polyline_length};

/// The topology of a path from the anchor (its first point).
#[derive(Clone, Debug, Serialize)]
pub struct PathReport {
    /// The raw path's winding vector (one entry per obstacle, scene order).
    pub winding: Vec<f64>,
    /// The taut tether.
    pub taut: Vec<[f64; 2]>,
    /// Its length.
    pub taut_length: f64,
    /// Its winding vector.
    pub taut_winding: Vec<f64>,
    /// The largest `|taut_winding|`.
    pub max_abs_winding: f64,
    /// Whether it reaches the threshold.
    pub tangled: bool,
    /// `Σ |W|²` of the raw path.
    pub energy: f64,
    /// Length of the raw path.
    pub path_length: f64,
    /// With a friction coefficient: the taut tether's wrap angle on each obstacle (radians, scene
    /// order; [`TetherState::wrap_angles`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wrap_angles: Option<Vec<f64>>,
    /// Their sum θ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wrap_total: Option<f64>,
    /// `e^{μθ}`: the capstan tension ratio.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub capstan_ratio: Option<f64>,
}

/// The report of `path` in `space`, tangled at `threshold`; with `mu`, the wrap angles and the
/// capstan ratio at that friction coefficient too.
pub fn path_report(
    space: Arc<FreeSpace>,
    path: &[Vec2],
    threshold: f64,
    mu: Option<f64>,
) -> Result<PathReport, TopoError> {
    let tether = TetherState::from_path(space.clone(), path)?;
    let taut = tether.taut();
    let wrap = mu.map(|_| tether.wrap_angles());
    let total = wrap.as_ref().map(|w| w.iter().sum::<f64>());
    let winding = winding_vector(path, space.centers());
    let taut_winding = winding_vector(&taut, space.centers());
    Ok(PathReport {
        energy: Barrier::default().energy(&winding),
        winding,
        taut: taut.iter().map(|p| [p.x, p.y]).collect(),
        taut_length: polyline_length(&taut),
        max_abs_winding: max_abs(&taut_winding),
        tangled: is_tangled(&taut_winding, threshold),
        taut_winding,
        path_length: polyline_length(path),
        capstan_ratio: mu.zip(total).map(|(m, t)| (m * t).exp()),
        wrap_angles: wrap,
        wrap_total: total,
    })
}
