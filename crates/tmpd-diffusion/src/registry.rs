//! The planner registry: every planner's name (the `--planner` and `--planners` values, the keys of
//! `trials.jsonl` and `results.json`), how it is built from settings, and the robot radius the
//! benchmark gives it. Every front end (the CLI, the benchmark) goes through it.
//!
//! Settings are each planner's serde config (`RrtConnectConfig`, `TopoRrtConfig`,
//! `TopoAstarConfig`, [`MpdConfig`], [`TmpdConfig`]); a build takes a JSON object of overrides that
//! is merged into the defaults, so any field can be set by name and an unknown one is an error.

use crate::{DiffusionError, MpdConfig, MpdPlanner, Prior, TmpdConfig, TmpdPlanner};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::sync::Arc;
use tmpd_plan::{
    Planner, RrtConnect, RrtConnectConfig, TopoAstar, TopoAstarConfig, TopoRrt, TopoRrtConfig, TopoVg, TopoVgConfig,
};
use tmpd_topo::{CapstanVeto, VetoMode};

/// A planner of the registry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlannerKind {
    /// Grid A* over (lattice point, homotopy class), pruning tangled states (paper baseline).
    TopoAstar,
    /// RRT pruning tangled branches (paper baseline).
    TopoRrt,
    /// Motion Planning Diffusion: guided samples of the diffusion model (tether-blind).
    Mpd,
    /// TMPD: the thermodynamic sampling schedule and the topological back-end.
    Tmpd,
    /// Tether-blind bidirectional RRT (a reference point, not in the paper's tables).
    RrtConnect,
    /// The shortest tangle-free path on the tangent graph (ours: the benchmark's ground truth).
    TopoVg,
    /// MPD under the paper's protocol: one batch on MPD's schedule, no repair, no retries, none of
    /// ours ([`MpdConfig::paper`]).
    MpdPaper,
    /// TMPD under the paper's protocol: one batch on the thermodynamic schedule, no repair, no
    /// retries, then Algorithm 1 ([`TmpdConfig::paper`]).
    TmpdPaper,
}

impl std::fmt::Display for PlannerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for PlannerKind {
    type Err = DiffusionError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL.into_iter().find(|k| k.name() == s).ok_or_else(|| DiffusionError::UnknownPlanner { name: s.into() })
    }
}

/// Which vetoes the tethered planners apply (issue 20; `--veto winding|capstan|both`): the
/// paper's winding veto `max |W| < W_th`, the capstan (snag) veto `e^{μθ} < K`, or both.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VetoKind {
    /// The paper's winding veto alone.
    #[default]
    Winding,
    /// The capstan veto alone (the winding threshold lifted to `f64::MAX`).
    Capstan,
    /// Both.
    Both,
}

/// Recursively merges `patch` into `base` (objects field by field, anything else replaced). An
/// object whose `"kind"` differs from the base's is another variant of a tagged enum (a barrier, a
/// class key): it replaces the base whole.
pub fn merge_settings(base: &mut Value, patch: &Value) {
    match (base, patch) {
        (Value::Object(b), Value::Object(p)) if p.get("kind").is_none_or(|k| b.get("kind") == Some(k)) => {
            for (k, v) in p {
                match b.get_mut(k) {
                    Some(slot) => merge_settings(slot, v),
                    None => {
                        b.insert(k.clone(), v.clone());
                    }
                }
            }
        }
        (b, p) => *b = p.clone(),
    }
}

impl PlannerKind {
    /// All of them, in table order.
    pub const ALL: [PlannerKind; 8] = [
        PlannerKind::TopoRrt,
        PlannerKind::TopoAstar,
        PlannerKind::MpdPaper,
        PlannerKind::Mpd,
        PlannerKind::TmpdPaper,
        PlannerKind::Tmpd,
        PlannerKind::RrtConnect,
        PlannerKind::TopoVg,
    ];
    /// The planners of Table II (lifelong navigation): the paper's four, MPD and TMPD also under
    /// the paper's protocol, and the optimum, Topo-VG.
    pub const TABLE_II: [PlannerKind; 7] = [
        PlannerKind::TopoAstar,
        PlannerKind::TopoRrt,
        PlannerKind::MpdPaper,
        PlannerKind::Mpd,
        PlannerKind::TmpdPaper,
        PlannerKind::Tmpd,
        PlannerKind::TopoVg,
    ];
    /// The planners of the paper's Table I (tether-free queries), each also under the paper's
    /// protocol.
    pub const TABLE_I: [PlannerKind; 4] =
        [PlannerKind::MpdPaper, PlannerKind::Mpd, PlannerKind::TmpdPaper, PlannerKind::Tmpd];

    /// The command-line and JSON name.
    pub fn name(self) -> &'static str {
        match self {
            PlannerKind::TopoAstar => "topo-astar",
            PlannerKind::TopoRrt => "topo-rrt",
            PlannerKind::Mpd => "mpd",
            PlannerKind::Tmpd => "tmpd",
            PlannerKind::RrtConnect => "rrt-connect",
            PlannerKind::TopoVg => "topo-vg",
            PlannerKind::MpdPaper => "mpd-paper",
            PlannerKind::TmpdPaper => "tmpd-paper",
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
            PlannerKind::TopoVg => "Topo-VG",
            PlannerKind::MpdPaper => "MPD (paper protocol)",
            PlannerKind::TmpdPaper => "TMPD (paper protocol)",
        }
    }

    /// Every name, comma-separated (for messages).
    pub fn names() -> String {
        Self::ALL.map(Self::name).join(", ")
    }

    /// Parses a comma-separated list of names.
    pub fn parse_list(s: &str) -> Result<Vec<PlannerKind>, DiffusionError> {
        let mut out = Vec::new();
        for name in s.split(',').map(str::trim).filter(|n| !n.is_empty()) {
            let k: PlannerKind = name.parse()?;
            if out.contains(&k) {
                return Err(DiffusionError::DuplicatePlanner { name: name.into() });
            }
            out.push(k);
        }
        if out.is_empty() {
            return Err(DiffusionError::NoPlanner);
        }
        Ok(out)
    }

    /// Whether it needs the diffusion model.
    pub fn uses_model(self) -> bool {
        matches!(self, PlannerKind::Mpd | PlannerKind::Tmpd | PlannerKind::MpdPaper | PlannerKind::TmpdPaper)
    }

    /// Whether it is a paper-protocol row (one batch, no repair): such a row may honestly find no
    /// collision-free sample, or only tangling candidates, where ours would retry.
    pub fn is_paper_protocol(self) -> bool {
        matches!(self, PlannerKind::MpdPaper | PlannerKind::TmpdPaper)
    }

    /// Whether it is TMPD (under either protocol).
    pub fn is_tmpd(self) -> bool {
        matches!(self, PlannerKind::Tmpd | PlannerKind::TmpdPaper)
    }

    /// Whether it keeps the tether below the tangle threshold (prunes or vetoes tangled paths).
    pub fn is_tether_aware(self) -> bool {
        matches!(
            self,
            PlannerKind::TopoAstar
                | PlannerKind::TopoRrt
                | PlannerKind::Tmpd
                | PlannerKind::TmpdPaper
                | PlannerKind::TopoVg
        )
    }

    /// The robot radius the benchmark plans and checks this planner at: 0.05, except the paper's
    /// relaxed 0.02 for Topo-A* on its grid (paper Sec. V-A). A benchmark setting only: a caller
    /// that names a radius always gets it.
    pub fn benchmark_robot_radius(self) -> f64 {
        if self == PlannerKind::TopoAstar { 0.02 } else { 0.05 }
    }

    /// Adds to `overrides` (see [`PlannerKind::build`]) the setting that makes it check the veto in
    /// `mode` (issue 16), wherever its config keeps it; nothing for the planners with no veto
    /// (MPD, RRTConnect).
    pub fn add_veto_mode(self, overrides: &mut Value, mode: VetoMode) {
        self.add_tether_setting(overrides, "veto", serde_json::json!(mode));
    }

    /// Adds to `overrides` a tether length budget (issue 16; `None`: none) for the planners that
    /// keep one; nothing for MPD and RRTConnect.
    pub fn add_tether_length(self, overrides: &mut Value, limit: Option<f64>) {
        self.add_tether_setting(overrides, "tether_length", serde_json::json!(limit));
    }

    /// Adds to `overrides` the vetoes `kind` (issue 20), the capstan veto at `capstan`, for the
    /// planners that keep a tether; nothing for MPD and RRTConnect. `Capstan` alone lifts the
    /// winding threshold to `f64::MAX` (JSON has no ∞); `Winding` leaves the settings as they are.
    pub fn add_veto_kind(self, overrides: &mut Value, kind: VetoKind, capstan: CapstanVeto) {
        if kind != VetoKind::Winding {
            self.add_tether_setting(overrides, "capstan", serde_json::json!(capstan));
        }
        if kind == VetoKind::Capstan {
            self.add_tether_setting(overrides, "threshold", serde_json::json!(f64::MAX));
        }
    }

    /// A tethered planner's `field` in its `settings` (TMPD: in its back-end); `None` where it
    /// is absent or null, and for the planners without a tether model.
    pub fn tether_setting<'a>(self, settings: &'a Value, field: &str) -> Option<&'a Value> {
        let v = match self {
            PlannerKind::TopoAstar | PlannerKind::TopoRrt | PlannerKind::TopoVg => settings.get(field),
            PlannerKind::Tmpd | PlannerKind::TmpdPaper => settings.get("backend")?.get(field),
            PlannerKind::Mpd | PlannerKind::MpdPaper | PlannerKind::RrtConnect => None,
        };
        v.filter(|v| !v.is_null())
    }

    /// Sets a tethered planner's `field` where its config keeps it (TMPD: in its back-end).
    /// Overrides that are not an object are left for [`PlannerKind::build`] to refuse.
    fn add_tether_setting(self, overrides: &mut Value, field: &str, value: Value) {
        let patch = match self {
            PlannerKind::TopoAstar | PlannerKind::TopoRrt | PlannerKind::TopoVg => serde_json::json!({ field: value }),
            PlannerKind::Tmpd | PlannerKind::TmpdPaper => serde_json::json!({ "backend": { field: value } }),
            PlannerKind::Mpd | PlannerKind::MpdPaper | PlannerKind::RrtConnect => return,
        };
        if overrides.is_null() || overrides.is_object() {
            merge_settings(overrides, &patch);
        }
    }

    /// Its default settings, as JSON.
    pub fn default_settings(self) -> Value {
        let v = match self {
            PlannerKind::TopoAstar => serde_json::to_value(TopoAstarConfig::default()),
            PlannerKind::TopoRrt => serde_json::to_value(TopoRrtConfig::default()),
            PlannerKind::RrtConnect => serde_json::to_value(RrtConnectConfig::default()),
            PlannerKind::TopoVg => serde_json::to_value(TopoVgConfig::default()),
            PlannerKind::Mpd => serde_json::to_value(MpdConfig::default()),
            PlannerKind::Tmpd => serde_json::to_value(TmpdConfig::default()),
            PlannerKind::MpdPaper => serde_json::to_value(MpdConfig::paper()),
            PlannerKind::TmpdPaper => serde_json::to_value(TmpdConfig::paper()),
        };
        v.unwrap_or_default()
    }

    /// Its config: the defaults with `overrides` (a JSON object, possibly empty or null) merged in.
    fn config<T: DeserializeOwned>(self, overrides: &Value) -> Result<T, DiffusionError> {
        let mut v = self.default_settings();
        match overrides {
            Value::Null => {}
            Value::Object(_) => merge_settings(&mut v, overrides),
            got => return Err(DiffusionError::SettingsNotAnObject { planner: self, got: got.clone() }),
        }
        serde_json::from_value(v).map_err(|source| DiffusionError::InvalidSetting { planner: self, source })
    }

    /// Builds the planner with its defaults and `overrides` (see [`PlannerKind::config`]); the
    /// diffusion planners need `model`.
    pub fn build(
        self,
        model: Option<Arc<dyn Prior>>,
        overrides: &Value,
    ) -> Result<Box<dyn Planner + Send>, DiffusionError> {
        let model = || model.clone().ok_or(DiffusionError::NeedsModel { planner: self });
        Ok(match self {
            PlannerKind::TopoAstar => Box::new(TopoAstar::new(self.config(overrides)?)),
            PlannerKind::TopoRrt => Box::new(TopoRrt::new(self.config(overrides)?)),
            PlannerKind::RrtConnect => Box::new(RrtConnect { cfg: self.config(overrides)? }),
            PlannerKind::TopoVg => Box::new(TopoVg::new(self.config(overrides)?)),
            PlannerKind::Mpd | PlannerKind::MpdPaper => {
                let cfg = self.config(overrides)?;
                Box::new(MpdPlanner { cfg, name: self.name(), ..MpdPlanner::new(model()?) })
            }
            PlannerKind::Tmpd | PlannerKind::TmpdPaper => {
                let cfg = self.config(overrides)?;
                let mut p = TmpdPlanner::with_config(model()?, cfg);
                p.name = self.name();
                Box::new(p)
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_parses_back_to_its_planner() {
        for k in PlannerKind::ALL {
            assert_eq!(k.name().parse::<PlannerKind>().ok(), Some(k));
            assert_eq!(serde_json::to_value(k).ok(), Some(Value::String(k.name().into())), "the JSON key is the name");
        }
        assert!(matches!("astar".parse::<PlannerKind>(), Err(DiffusionError::UnknownPlanner { .. })));
        assert!(matches!(PlannerKind::parse_list("mpd, mpd"), Err(DiffusionError::DuplicatePlanner { .. })));
        assert!(matches!(PlannerKind::parse_list(" , "), Err(DiffusionError::NoPlanner)));
        assert_eq!(PlannerKind::parse_list("tmpd,topo-rrt").ok(), Some(vec![PlannerKind::Tmpd, PlannerKind::TopoRrt]));
    }

    #[test]
    fn overrides_set_fields_by_name_and_refuse_unknown_ones() {
        let p = PlannerKind::TopoAstar.build(None, &serde_json::json!({"resolution": 0.02})).ok();
        assert_eq!(p.map(|p| p.settings()["resolution"].clone()), Some(serde_json::json!(0.02)));
        let e = PlannerKind::TopoRrt.build(None, &serde_json::json!({"stepp": 0.1})).err();
        assert!(matches!(e, Some(DiffusionError::InvalidSetting { planner: PlannerKind::TopoRrt, .. })));
        let e = PlannerKind::TopoRrt.build(None, &serde_json::json!([1])).err();
        assert!(matches!(e, Some(DiffusionError::SettingsNotAnObject { .. })));
        assert!(matches!(PlannerKind::Mpd.build(None, &Value::Null).err(), Some(DiffusionError::NeedsModel { .. })));
        for k in PlannerKind::ALL.into_iter().filter(|k| !k.uses_model()) {
            let p = k.build(None, &Value::Null).ok();
            assert_eq!(p.map(|p| p.settings()), Some(k.default_settings()), "{k}: settings round-trip");
        }
    }

    #[test]
    fn every_built_planner_answers_to_its_registry_name() {
        let prior: Arc<dyn Prior> = Arc::new(crate::ScriptedPrior::straight(16));
        for k in PlannerKind::ALL {
            let p = k.build(Some(prior.clone()), &Value::Null).ok();
            assert_eq!(p.map(|p| p.name()), Some(k.name()));
        }
    }

    #[test]
    fn an_override_may_switch_the_variant_of_a_tagged_setting() {
        let log = serde_json::json!({"backend": {"barrier": {"kind": "log", "scale": 0.8, "knee": 0.95}}});
        let cfg: Option<TmpdConfig> = PlannerKind::Tmpd.config(&log).ok();
        assert_eq!(cfg.map(|c| c.backend.barrier), Some(tmpd_topo::Barrier::REFERENCE_LOG));
        let key = serde_json::json!({"key": {"kind": "winding", "tolerance": 0.1}});
        let cfg: Option<TopoAstarConfig> = PlannerKind::TopoAstar.config(&key).ok();
        assert_eq!(cfg.map(|c| c.key), Some(tmpd_topo::ClassKey::Winding { tolerance: 0.1 }));
    }

    #[test]
    fn the_veto_mode_reaches_every_tethered_planner_that_has_one() {
        let prior: Arc<dyn Prior> = Arc::new(crate::ScriptedPrior::straight(16));
        for k in PlannerKind::ALL.into_iter().filter(|k| k.is_tether_aware()) {
            let mut v = Value::Null;
            k.add_veto_mode(&mut v, VetoMode::Along);
            let settings = k.build(Some(prior.clone()), &v).map(|p| p.settings()).unwrap_or_default();
            let mode = if k.is_tmpd() { &settings["backend"]["veto"] } else { &settings["veto"] };
            assert_eq!(mode, "along", "{k}");
            let default = k.default_settings();
            let mode = if k.is_tmpd() { &default["backend"]["veto"] } else { &default["veto"] };
            assert_eq!(mode, "end", "{k}: the paper's by default");
        }
        // Other settings stay; a planner without a veto gets nothing.
        let mut v = serde_json::json!({"backend": {"length_weight": 2.0}});
        PlannerKind::Tmpd.add_veto_mode(&mut v, VetoMode::Along);
        assert_eq!(v, serde_json::json!({"backend": {"length_weight": 2.0, "veto": "along"}}));
        let mut v = Value::Null;
        PlannerKind::Mpd.add_veto_mode(&mut v, VetoMode::Along);
        assert!(v.is_null());
    }

    #[test]
    fn the_capstan_veto_reaches_every_tethered_planner() {
        let prior: Arc<dyn Prior> = Arc::new(crate::ScriptedPrior::straight(16));
        let at = CapstanVeto { mu: 0.5, max_ratio: 3.0 };
        for k in PlannerKind::ALL.into_iter().filter(|k| k.is_tether_aware()) {
            let get = |kind: VetoKind| {
                let mut v = Value::Null;
                k.add_veto_kind(&mut v, kind, at);
                let s = k.build(Some(prior.clone()), &v).map(|p| p.settings()).unwrap_or_default();
                if k.is_tmpd() { s["backend"].clone() } else { s }
            };
            let (w, c, b) = (get(VetoKind::Winding), get(VetoKind::Capstan), get(VetoKind::Both));
            assert!(w["capstan"].is_null() && w["threshold"] == 0.95, "{k}: the paper's by default: {w}");
            assert_eq!(c["capstan"], serde_json::json!({"mu": 0.5, "max_ratio": 3.0}), "{k}");
            assert_eq!(c["threshold"], f64::MAX, "{k}: capstan alone lifts the winding veto");
            assert!(b["capstan"] == c["capstan"] && b["threshold"] == 0.95, "{k}: both");
        }
        let mut v = Value::Null;
        PlannerKind::Mpd.add_veto_kind(&mut v, VetoKind::Both, at);
        assert!(v.is_null(), "MPD has no tether model");
    }

    #[test]
    fn the_paper_protocol_rows_run_the_papers_schedules_and_nothing_of_ours() {
        let mpd: MpdConfig = PlannerKind::MpdPaper.config(&Value::Null).unwrap_or_default();
        assert_eq!(mpd.sampler, crate::SamplerConfig::paper_mpd());
        let tmpd: TmpdConfig = PlannerKind::TmpdPaper.config(&Value::Null).unwrap_or_default();
        assert_eq!(tmpd.sampler, crate::SamplerConfig::paper_tmpd());
        for s in [&mpd.sampler, &tmpd.sampler] {
            assert_eq!((s.retries, s.repair_steps, s.denoise_steps, s.final_evaluations), (0, 0, 0, None));
        }
        assert_eq!(tmpd.backend, tmpd_plan::BackendConfig::default(), "Algorithm 1 as the paper gives it");
        assert_eq!(tmpd.candidates, crate::Candidates::Diffusion);
        // The same schedules as ours apart from our additions.
        let ours = TmpdConfig::default().sampler;
        assert_eq!((ours.samples, ours.noise_scale, ours.guide_fraction), (70, 0.8, 0.1));
        assert_eq!((ours.guide_steps, ours.final_steps), (10, 10));
    }

    #[test]
    fn nested_overrides_merge_into_the_defaults() {
        let mut v = PlannerKind::Tmpd.default_settings();
        merge_settings(&mut v, &serde_json::json!({"sampler": {"samples": 100}}));
        let cfg: TmpdConfig = serde_json::from_value(v).unwrap_or_default();
        assert_eq!(cfg.sampler.samples, 100);
        assert_eq!(cfg.sampler.noise_scale, TmpdConfig::default().sampler.noise_scale, "the rest stays");
    }
}
