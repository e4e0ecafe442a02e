//! TMPD's topological back-end (paper, Algorithm 1), independent of where candidates come from:
//! group the candidates into homotopy classes, score each class by
//! `J_total = J_topo(hist ∪ τ) + λ·J_len(τ)`, sort, then lazily extend the tether by each class in
//! that order and return the first whose taut tether passes the veto `max |W| < W_th`; when none
//! passes, the best-scored one (the paper's fallback). Under [`VetoMode::Along`] (ours, issue 16) a
//! candidate passes only if history ∪ every prefix of it does too: the paper's check at the end
//! lets a step wind an obstacle past the threshold and back. With a tether length budget (ours,
//! issue 16), a candidate passes only if its taut tether stays within the budget at every instant.
//! With the capstan veto (ours, issue 20), only if its taut tether's capstan ratio `e^{μθ}` (θ: the
//! total angle it wraps its obstacles) stays below `max_ratio`: a tether the robot can still slide.

use crate::PlanError;
use serde::{Deserialize, Serialize};
use tmpd_geom::{Vec2, polyline_length};
use tmpd_topo::{
    Barrier, CapstanVeto, ClassKey, DEFAULT_THRESHOLD, HomotopyKey, TetherState, Veto, VetoMode, same_winding_class,
    slides, winding_vector, within_tether_length,
};

/// Back-end settings; the defaults are the paper's, except the class key: exact by default (ours),
/// where the reference code groups by winding vectors within 0.3.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BackendConfig {
    /// λ, the weight of the candidate's length against the topological energy.
    pub length_weight: f64,
    /// Φ in `J_topo = Σ Φ(|W|)`.
    pub barrier: Barrier,
    /// The veto threshold `W_th`.
    pub threshold: f64,
    /// How candidates are grouped (default exact; the reference code: winding vectors within 0.3).
    pub class_key: ClassKey,
    /// When the veto is checked: at the end (the paper's), or also at every prefix (`along`).
    pub veto: VetoMode,
    /// Tether length budget (`None`: none, the paper's): a candidate passes only if the taut
    /// tether of history ∪ every prefix of it stays within it.
    pub tether_length: Option<f64>,
    /// The capstan (snag) veto, besides the winding veto (`None`: none, the paper's): on the
    /// final taut tether, and under `along` at every vertex of the candidate too.
    pub capstan: Option<CapstanVeto>,
}

impl Default for BackendConfig {
    fn default() -> Self {
        // λ = 0.8 as in the reference code (the paper gives no value).
        Self {
            length_weight: 0.8,
            barrier: Barrier::default(),
            threshold: DEFAULT_THRESHOLD,
            class_key: ClassKey::Exact,
            veto: VetoMode::End,
            tether_length: None,
            capstan: None,
        }
    }
}

/// One homotopy class of the pool, represented by its best-scored member.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClassScore {
    /// Index of the representative in the candidate list.
    pub candidate: usize,
    /// How many candidates fell into the class.
    pub members: usize,
    /// `J_topo(hist ∪ τ)` on the raw concatenation.
    pub topo_energy: f64,
    /// `J_len(τ)`.
    pub length: f64,
    /// `J_topo + λ·J_len`.
    pub total: f64,
}

/// What the back-end chose and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Selection {
    /// Index of the chosen candidate.
    pub candidate: usize,
    /// The classes, best score first.
    pub classes: Vec<ClassScore>,
    /// How many taut tethers were computed (lazy evaluation).
    pub evaluated: usize,
    /// Whether the chosen one passed the veto, in the configured mode (false: the fallback).
    pub tangle_free: bool,
    /// `max |W|` of the taut tether of history ∪ chosen candidate.
    pub max_abs_winding: f64,
}

/// Runs Algorithm 1 on `candidates` (collision-free paths from the tether's end to the goal).
/// `None` when there are no candidates; an empty candidate is an error.
pub fn select(
    tether: &TetherState,
    candidates: &[Vec<Vec2>],
    cfg: &BackendConfig,
) -> Result<Option<Selection>, PlanError> {
    crate::planner::check_positive("backend.threshold", cfg.threshold, true)?;
    crate::planner::check_class_key("backend.class_key.tolerance", &cfg.class_key)?;
    if let Some(limit) = cfg.tether_length {
        crate::planner::check_positive("backend.tether_length", limit, true)?;
    }
    crate::planner::check_capstan(["backend.capstan.mu", "backend.capstan.max_ratio"], cfg.capstan)?;
    if !cfg.length_weight.is_finite() {
        let (field, value) = ("backend.length_weight", cfg.length_weight);
        return Err(PlanError::InvalidSetting { field, value, expected: "a finite number" });
    }
    if let Some(index) = candidates.iter().position(|c| c.is_empty()) {
        return Err(PlanError::EmptyCandidate { index });
    }
    let space = tether.space();
    let centers = space.centers();
    let veto = Veto::new(cfg.threshold);
    let mut classes: Vec<(ClassScore, Option<HomotopyKey>, Vec<f64>)> = Vec::new();
    for (i, cand) in candidates.iter().enumerate() {
        let w = winding_vector(cand, centers);
        // Winding is additive, and the history's equals its taut tether's.
        let global: Vec<f64> = tether.winding().iter().zip(&w).map(|(a, b)| a + b).collect();
        let topo_energy = cfg.barrier.energy(&global);
        let length = polyline_length(cand);
        let score = ClassScore {
            candidate: i,
            members: 1,
            topo_energy,
            length,
            total: topo_energy + cfg.length_weight * length,
        };
        let (key, found) = match cfg.class_key {
            ClassKey::Exact => {
                let key = space.homotopy_key(cand)?;
                let found = classes.iter().position(|c| c.1.as_ref() == Some(&key));
                (Some(key), found)
            }
            ClassKey::Winding { tolerance } => {
                (None, classes.iter().position(|c| same_winding_class(&c.2, &w, tolerance)))
            }
        };
        match found {
            Some(j) => {
                let c = &mut classes[j].0;
                let members = c.members + 1;
                if score.total < c.total {
                    *c = score;
                }
                c.members = members;
            }
            None => classes.push((score, key, w)),
        }
    }
    let mut classes: Vec<ClassScore> = classes.into_iter().map(|c| c.0).collect();
    classes.sort_by(|a, b| a.total.total_cmp(&b.total).then(a.candidate.cmp(&b.candidate)));
    let Some(best) = classes.first() else { return Ok(None) };
    let fallback = best.candidate;
    let mut first_winding = None;
    for (evaluated, class) in classes.iter().enumerate() {
        let mut next = tether.clone();
        next.extend(&candidates[class.candidate][1..])?;
        let w = next.max_abs_winding();
        first_winding.get_or_insert(w);
        let cand = &candidates[class.candidate];
        let along = || veto.allows_along(tether.winding(), cand, centers);
        let budget = || -> Result<bool, PlanError> {
            Ok(cfg.tether_length.is_none()
                || within_tether_length(cfg.tether_length, tether.max_taut_length_along(cand)?))
        };
        // Under `along`, the capstan veto holds at every vertex of the candidate too.
        let slides_along = || -> Result<bool, PlanError> {
            if cfg.capstan.is_none() || cfg.veto == VetoMode::End {
                return Ok(true);
            }
            crate::planner::slides_along(tether, cfg.capstan, cand)
        };
        if veto.allows(next.winding())
            && (cfg.veto == VetoMode::End || along())
            && budget()?
            && slides(cfg.capstan, &next)
            && slides_along()?
        {
            let candidate = class.candidate;
            return Ok(Some(Selection {
                candidate,
                classes,
                evaluated: evaluated + 1,
                tangle_free: true,
                max_abs_winding: w,
            }));
        }
    }
    let evaluated = classes.len();
    let max_abs_winding = first_winding.unwrap_or(0.0);
    Ok(Some(Selection { candidate: fallback, classes, evaluated, tangle_free: false, max_abs_winding }))
}
