//! One query's path, judged: what the front ends (`tmpd plan`, the Python package) report about
//! it — the tether after it, at the end of the path and at every instant along it.

use crate::{PlanError, PlanOutcome, PlanStats};
use serde::Serialize;
use tmpd_topo::{TetherState, Veto, max_abs_winding_along, within_tether_length};

/// A planned path and what it does to the tether.
#[derive(Clone, Debug, Serialize)]
pub struct QueryReport {
    /// The planner's name.
    pub planner: &'static str,
    /// The path, start to goal.
    pub path: Vec<[f64; 2]>,
    /// Planning time.
    pub time_s: f64,
    /// The taut tether of tether ∪ path is below the threshold.
    pub tangle_free: bool,
    /// Its `max |W|`.
    pub max_abs_winding: f64,
    /// Tether ∪ every prefix of the path stays below the threshold.
    pub tangle_free_along: bool,
    /// `max |W_tether + W_prefix|` over the prefixes.
    pub max_abs_winding_along: f64,
    /// Length of the taut tether after the path.
    pub taut_length: f64,
    /// The longest the taut tether gets along the path.
    pub max_taut_length_along: f64,
    /// What the planner did.
    pub stats: PlanStats,
    /// Under a tether length budget: whether the tether stayed within it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub within_tether_length: Option<bool>,
}

/// Judges `out`, planned by `planner` from the end of `tether`, against the tangle threshold and
/// a tether length budget (`None`: none).
pub fn judge(
    planner: &'static str,
    tether: &TetherState,
    out: PlanOutcome,
    threshold: f64,
    tether_length: Option<f64>,
) -> Result<QueryReport, PlanError> {
    let veto = Veto::new(threshold);
    let mut after = tether.clone();
    after.extend(&out.path)?;
    let along = max_abs_winding_along(tether.winding(), &out.path, tether.space().centers());
    let longest = tether.max_taut_length_along(&out.path)?;
    let tangle_free = veto.allows(after.winding());
    Ok(QueryReport {
        planner,
        path: out.path.iter().map(|p| [p.x, p.y]).collect(),
        time_s: out.stats.time_s,
        tangle_free,
        max_abs_winding: after.max_abs_winding(),
        tangle_free_along: tangle_free && veto.allows(&[along]),
        max_abs_winding_along: along,
        taut_length: after.taut_length(),
        max_taut_length_along: longest,
        stats: out.stats,
        within_tether_length: tether_length.map(|_| within_tether_length(tether_length, longest)),
    })
}
