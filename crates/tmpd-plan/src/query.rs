//! One query's path, judged: what the front ends (`tmpd plan`, the Python package) report about
//! it — the tether after it, at the end of the path and at every instant along it.

use crate::{PlanError, PlanOutcome, PlanStats};
use serde::Serialize;
use tmpd_topo::{CapstanVeto, TetherState, Veto, max_abs_winding_along, within_tether_length};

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
    /// With a capstan setting (issue 20): `e^{μθ}` of the taut tether after the path.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub capstan_ratio: Option<f64>,
    /// The largest `e^{μθ}` at the path's vertices (its start included).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_capstan_ratio_along: Option<f64>,
    /// Whether that stayed below the setting's `max_ratio`: the tether slides all along.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slides: Option<bool>,
}

/// Judges `out`, planned by `planner` from the end of `tether`, against the tangle threshold, a
/// tether length budget (`None`: none) and a capstan setting (`None`: not reported).
pub fn judge(
    planner: &'static str,
    tether: &TetherState,
    out: PlanOutcome,
    threshold: f64,
    tether_length: Option<f64>,
    capstan: Option<CapstanVeto>,
) -> Result<QueryReport, PlanError> {
    let veto = Veto::new(threshold);
    let mut after = tether.clone();
    after.extend(&out.path)?;
    let along = max_abs_winding_along(tether.winding(), &out.path, tether.space().centers());
    let longest = tether.max_taut_length_along(&out.path)?;
    let tangle_free = veto.allows(after.winding());
    let capstan_along = match capstan {
        Some(c) => {
            let max = tether.capstan_ratio(c.mu).max(tether.max_capstan_ratio_along(&out.path, c.mu)?);
            Some((c, after.capstan_ratio(c.mu), max))
        }
        None => None,
    };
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
        capstan_ratio: capstan_along.map(|c| c.1),
        max_capstan_ratio_along: capstan_along.map(|c| c.2),
        slides: capstan_along.map(|(c, _, max)| max < c.max_ratio),
    })
}
