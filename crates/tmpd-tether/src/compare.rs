//! How close the simulated cable is to the planner's tether model.

use crate::TetherError;
use serde::{Deserialize, Serialize};
use tmpd_geom::Vec2;
use tmpd_geom::query::closest_param;
use tmpd_topo::TetherState;

/// The cable checked against a [`TetherState`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Agreement {
    /// The cable's exact homotopy class (anchor → robot) equals that of the tether's history.
    pub agrees: bool,
    /// Symmetric Hausdorff distance between the cable and the taut tether (m).
    pub hausdorff: f64,
}

/// Compares the cable polyline `cable` (anchor → robot) with `tether`.
pub fn agreement(cable: &[Vec2], tether: &TetherState) -> Result<Agreement, TetherError> {
    let key = tether.space().homotopy_key(cable).map_err(TetherError::Topology)?;
    Ok(Agreement { agrees: key == tether.homotopy_key(), hausdorff: hausdorff(cable, &tether.taut()) })
}

/// Symmetric Hausdorff distance between two polylines, to within `1e-3` (each is sampled at that
/// spacing against the other's exact segments).
pub fn hausdorff(a: &[Vec2], b: &[Vec2]) -> f64 {
    directed(a, b).max(directed(b, a))
}

fn directed(a: &[Vec2], b: &[Vec2]) -> f64 {
    const STEP: f64 = 1e-3;
    // Squared distances, one `sqrt` per sample.
    let dist = |p: Vec2| -> f64 {
        if b.len() == 1 {
            return p.dist(b[0]);
        }
        b.windows(2)
            .map(|w| (p - w[0].lerp(w[1], closest_param(w[0], w[1], p))).norm2())
            .fold(f64::INFINITY, f64::min)
            .sqrt()
    };
    let mut worst = a.first().map_or(0.0, |&p| dist(p));
    for w in a.windows(2) {
        let n = (w[0].dist(w[1]) / STEP).ceil().max(1.0) as usize;
        for k in 1..=n {
            worst = worst.max(dist(w[0].lerp(w[1], k as f64 / n as f64)));
        }
    }
    worst
}
