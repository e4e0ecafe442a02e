//! The planners a benchmark can run, by name, with the settings the paper gives each.

use anyhow::{Result, bail};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use tmpd_diffusion::{DiffusionModel, MpdPlanner, SamplerConfig, TmpdPlanner};
use tmpd_plan::{Planner, RrtConnect, TopoAstar, TopoRrt};

/// A benchmarked planner.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlannerKind {
    /// Grid A* over (cell, homotopy class).
    TopoAstar,
    /// RRT pruning tangled branches.
    TopoRrt,
    /// Motion Planning Diffusion.
    Mpd,
    /// Topological Motion Planning Diffusion.
    Tmpd,
    /// Tether-blind bidirectional RRT (a reference point, not in the paper's tables).
    RrtConnect,
}

impl PlannerKind {
    /// All of them, in table order.
    pub const ALL: [PlannerKind; 5] =
        [PlannerKind::TopoRrt, PlannerKind::TopoAstar, PlannerKind::Mpd, PlannerKind::Tmpd, PlannerKind::RrtConnect];

    /// The command-line and JSON name.
    pub fn name(self) -> &'static str {
        match self {
            PlannerKind::TopoAstar => "topo-astar",
            PlannerKind::TopoRrt => "topo-rrt",
            PlannerKind::Mpd => "mpd",
            PlannerKind::Tmpd => "tmpd",
            PlannerKind::RrtConnect => "rrt-connect",
        }
    }

    /// The name in the paper's tables.
    pub fn label(self) -> &'static str {
        match self {
            PlannerKind::TopoAstar => "Topo-A*",
            PlannerKind::TopoRrt => "Topo-RRT",
            PlannerKind::Mpd => "MPD",
            PlannerKind::Tmpd => "TMPD",
            PlannerKind::RrtConnect => "RRTConnect",
        }
    }

    /// Parses a comma-separated list of names.
    pub fn parse_list(s: &str) -> Result<Vec<PlannerKind>> {
        let mut out = Vec::new();
        for name in s.split(',').map(str::trim).filter(|n| !n.is_empty()) {
            match PlannerKind::ALL.iter().find(|k| k.name() == name) {
                Some(&k) if !out.contains(&k) => out.push(k),
                Some(_) => bail!("planner '{name}' is listed twice"),
                None => {
                    bail!("unknown planner '{name}' (known: {})", PlannerKind::ALL.map(PlannerKind::name).join(", "))
                }
            }
        }
        if out.is_empty() {
            bail!("no planner given");
        }
        Ok(out)
    }

    /// Whether it needs the diffusion model.
    pub fn uses_model(self) -> bool {
        matches!(self, PlannerKind::Mpd | PlannerKind::Tmpd)
    }

    /// The collision radius it plans for: the paper relaxes Topo-A*'s to 0.02 on its grid.
    pub fn robot_radius(self) -> f64 {
        if self == PlannerKind::TopoAstar { 0.02 } else { 0.05 }
    }

    /// Builds the planner; `sampler` replaces a diffusion planner's schedule.
    pub fn build(
        self,
        model: Option<&Arc<DiffusionModel>>,
        sampler: Option<&SamplerConfig>,
    ) -> Result<Box<dyn Planner + Send>> {
        let model = || match model {
            Some(m) => Ok(m.clone()),
            None => bail!("planner {} needs a diffusion model", self.name()),
        };
        Ok(match self {
            PlannerKind::TopoAstar => Box::new(TopoAstar::default()),
            PlannerKind::TopoRrt => Box::new(TopoRrt::default()),
            PlannerKind::RrtConnect => Box::new(RrtConnect::default()),
            PlannerKind::Mpd => {
                let mut p = MpdPlanner::new(model()?);
                if let Some(s) = sampler {
                    p.cfg = s.clone();
                }
                Box::new(p)
            }
            PlannerKind::Tmpd => {
                let mut p = TmpdPlanner::new(model()?);
                if let Some(s) = sampler {
                    p.cfg = s.clone();
                }
                Box::new(p)
            }
        })
    }
}
