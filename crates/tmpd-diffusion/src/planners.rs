//! The diffusion planners: MPD (Carvalho et al.: guided samples, then the collision-free one with
//! the least length + smoothness) and TMPD (its thermodynamic schedule, then the topological
//! back-end over the collision-free samples). Both draw batch after batch (our retries) until they
//! have what they need, the retries are spent, or the stop condition ends the call: it is read
//! between batches, its iteration budget counts batches.

use crate::{Prior, SampleRequest, SamplerConfig, sample_batch};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use tmpd_geom::{Vec2, polyline_length, smoothness};
use tmpd_plan::{
    BackendConfig, PlanError, PlanOutcome, PlanRequest, PlanStats, Planner, Selection, StopClock, StopCondition,
    TopoVg, TopoVgConfig, backend,
};
use tmpd_topo::{FreeSpace, TetherState};

/// The guided samples of one query, over all its batches.
#[derive(Default)]
struct Batch {
    /// World coordinates.
    samples: Vec<Vec<Vec2>>,
    /// Indices of the collision-free ones.
    free: Vec<usize>,
    /// Batches drawn.
    batches: usize,
    /// Batches some of whose samples started where a retrace prefix ends.
    retraced: usize,
    /// Network evaluations over the batches.
    evaluations: usize,
}

impl Batch {
    /// Adds one batch of guided samples: the first on `cfg`, every later one a retry on its hotter
    /// [`SamplerConfig::retry_schedule`]. With `prefixes`, sample `i` starts where
    /// `prefixes[i % len]` ends and is appended to it.
    fn draw(
        &mut self,
        model: &dyn Prior,
        cfg: &SamplerConfig,
        req: &PlanRequest,
        prefixes: &[Vec<Vec2>],
        rng: &mut dyn Rng,
    ) -> Result<(), PlanError> {
        let retry;
        let cfg = if self.batches == 0 {
            cfg
        } else {
            retry = cfg.retry_schedule();
            &retry
        };
        self.batches += 1;
        self.retraced += usize::from(!prefixes.is_empty());
        let starts: Vec<Vec2> = prefixes.iter().filter_map(|p| p.last().copied()).collect();
        let sreq = SampleRequest {
            scene: req.scene,
            robot_radius: req.robot_radius,
            start: req.start,
            goal: req.goal,
            starts: &starts,
        };
        let batch = sample_batch(model, model.schedule(), model.normalizer(), &sreq, cfg, rng)
            .map_err(|e| PlanError::Model(Box::new(e)))?;
        self.evaluations += batch.evaluations;
        for (i, s) in batch.trajectories.into_iter().enumerate() {
            let s = match prefixes.get(i % prefixes.len().max(1)) {
                Some(p) => p.iter().chain(&s[1..]).copied().collect(),
                None => s,
            };
            if s.windows(2).all(|w| req.scene.segment_is_free(w[0], w[1], req.robot_radius)) {
                self.free.push(self.samples.len());
            }
            self.samples.push(s);
        }
        Ok(())
    }

    /// Retry batches drawn so far.
    fn retries(&self) -> usize {
        self.batches.saturating_sub(1)
    }

    /// The sampling counters.
    fn stats(&self, clock: &StopClock) -> PlanStats {
        PlanStats {
            time_s: clock.elapsed_s(),
            batches: Some(self.batches),
            evaluations: Some(self.evaluations),
            retries: Some(self.retries()),
            samples: Some(self.samples.len()),
            free_samples: Some(self.free.len()),
            ..PlanStats::default()
        }
    }

    /// Why the call ends without a path: the retries are spent with no free sample.
    fn no_free_sample(&self) -> PlanError {
        PlanError::NoFreeSample { batches: self.batches, samples: self.samples.len() }
    }

    /// The stop condition ended the call.
    fn timeout(&self, best: Option<Vec<Vec2>>, clock: &StopClock) -> PlanError {
        PlanError::Timeout { best, iterations: self.batches, time_s: clock.elapsed_s() }
    }
}

/// MPD's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MpdConfig {
    /// The sampling schedule ([`SamplerConfig::mpd`]: MPD's, plus our retries).
    pub sampler: SamplerConfig,
    /// Weight of smoothness against length when choosing among collision-free samples.
    pub smoothness_weight: f64,
}

impl Default for MpdConfig {
    fn default() -> Self {
        Self { sampler: SamplerConfig::mpd(), smoothness_weight: 1e-3 }
    }
}

impl MpdConfig {
    /// The paper's protocol: MPD's schedule with none of ours ([`SamplerConfig::paper_mpd`]).
    pub fn paper() -> Self {
        Self { sampler: SamplerConfig::paper_mpd(), ..Self::default() }
    }
}

/// The MPD planner.
pub struct MpdPlanner {
    /// The trained model.
    pub model: Arc<dyn Prior>,
    /// Its settings.
    pub cfg: MpdConfig,
    /// Its registry name (`mpd`, or `mpd-paper` under the paper's protocol).
    pub name: &'static str,
}

impl MpdPlanner {
    /// MPD with its default settings.
    pub fn new(model: Arc<dyn Prior>) -> Self {
        Self { model, cfg: MpdConfig::default(), name: "mpd" }
    }
}

impl Planner for MpdPlanner {
    fn name(&self) -> &'static str {
        self.name
    }

    fn settings(&self) -> serde_json::Value {
        serde_json::to_value(&self.cfg).unwrap_or_default()
    }

    fn plan(&mut self, req: &PlanRequest, stop: &StopCondition, rng: &mut dyn Rng) -> Result<PlanOutcome, PlanError> {
        req.validate()?;
        let clock = stop.start();
        // Batches until one has a collision-free sample, the retries are spent, or time is up.
        let mut batch = Batch::default();
        loop {
            batch.draw(&*self.model, &self.cfg.sampler, req, &[], rng)?;
            if !batch.free.is_empty() {
                break;
            }
            if batch.retries() >= self.cfg.sampler.retries {
                return Err(batch.no_free_sample());
            }
            if clock.should_stop_now(batch.batches) {
                return Err(batch.timeout(None, &clock));
            }
        }
        let cost = |t: &Vec<Vec2>| polyline_length(t) + self.cfg.smoothness_weight * smoothness(t);
        let best = batch.free.iter().map(|&i| &batch.samples[i]).min_by(|a, b| cost(a).total_cmp(&cost(b)));
        let path = best.cloned().ok_or_else(|| batch.no_free_sample())?;
        Ok(PlanOutcome { path, stats: batch.stats(&clock), tangle_free: None })
    }
}

/// The last query of a [`TmpdPlanner`]: its candidate pool and the back-end's choice.
#[derive(Clone, Debug)]
pub struct TmpdDecision {
    /// All guided samples.
    pub samples: Vec<Vec<Vec2>>,
    /// The collision-free ones (the back-end's first candidates), as indices into `samples`.
    pub free: Vec<usize>,
    /// Topo-VG's classes (`candidates: diffusion+topo-vg`), the back-end's candidates after `free`.
    pub topo_vg: Vec<Vec<Vec2>>,
    /// The back-end's selection; its candidate indices count `free`, then `topo_vg`.
    pub selection: Selection,
}

impl TmpdDecision {
    /// The back-end's candidate `i`.
    pub fn candidate(&self, i: usize) -> &[Vec2] {
        match self.free.get(i) {
            Some(&s) => &self.samples[s],
            None => &self.topo_vg[i - self.free.len()],
        }
    }
    /// The chosen path.
    pub fn chosen(&self) -> &[Vec2] {
        self.candidate(self.selection.candidate)
    }
}

/// Where TMPD's back-end takes its candidates from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Candidates {
    /// The paper's: the collision-free diffusion samples.
    #[default]
    #[serde(rename = "diffusion")]
    Diffusion,
    /// Ours (issue 16): also the shortest tangle-free paths of Topo-VG's `topo_vg_classes` best
    /// classes, planned under the back-end's veto and length budget, so that the pool holds a
    /// tangle-free class whenever one exists.
    #[serde(rename = "diffusion+topo-vg")]
    DiffusionTopoVg,
}

impl Candidates {
    /// The name on the command line and in the settings.
    pub fn name(self) -> &'static str {
        match self {
            Candidates::Diffusion => "diffusion",
            Candidates::DiffusionTopoVg => "diffusion+topo-vg",
        }
    }
}

impl std::str::FromStr for Candidates {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        [Candidates::Diffusion, Candidates::DiffusionTopoVg]
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| format!("unknown candidate source '{s}' (expected diffusion or diffusion+topo-vg)"))
    }
}

/// TMPD's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TmpdConfig {
    /// The sampling schedule ([`SamplerConfig::tmpd`]: the paper's thermodynamic one, plus our
    /// retries).
    pub sampler: SamplerConfig,
    /// The back-end (the paper's Algorithm 1 and its settings).
    pub backend: BackendConfig,
    /// Ours: retries where every candidate tangles, and collision retries after the first, are
    /// paths that first retrace the tether ([`retrace_prefixes`]), and so are
    /// [`SamplerConfig::first_unwind`] samples of the first batch. Off = plain batches only.
    pub unwind: bool,
    /// Where the back-end's candidates come from (default: the paper's, diffusion only).
    pub candidates: Candidates,
    /// With `candidates: diffusion+topo-vg`: how many of Topo-VG's best classes join the pool.
    pub topo_vg_classes: usize,
}

impl Default for TmpdConfig {
    fn default() -> Self {
        Self {
            sampler: SamplerConfig::tmpd(),
            backend: BackendConfig::default(),
            unwind: true,
            candidates: Candidates::Diffusion,
            topo_vg_classes: 4,
        }
    }
}

impl TmpdConfig {
    /// The paper's protocol: the thermodynamic schedule with none of ours
    /// ([`SamplerConfig::paper_tmpd`]; with no retries, `unwind` has nothing to do), then
    /// Algorithm 1 over the diffusion candidates.
    pub fn paper() -> Self {
        Self { sampler: SamplerConfig::paper_tmpd(), unwind: false, ..Self::default() }
    }
}

/// The TMPD planner: the thermodynamic sampling schedule, then the topological back-end.
pub struct TmpdPlanner {
    /// The trained model.
    pub model: Arc<dyn Prior>,
    /// Its settings.
    pub cfg: TmpdConfig,
    /// What the last successful query saw and chose (for figures).
    pub last: Option<TmpdDecision>,
    /// Its registry name (`tmpd`, or `tmpd-paper` under the paper's protocol).
    pub name: &'static str,
    /// The Topo-VG candidate source (its tangent graph is kept across the steps of a scene).
    topo_vg: TopoVg,
}

impl TmpdPlanner {
    /// TMPD with its default settings (the paper's schedule and back-end, plus our retries).
    pub fn new(model: Arc<dyn Prior>) -> Self {
        Self::with_config(model, TmpdConfig::default())
    }
    /// TMPD with these settings.
    pub fn with_config(model: Arc<dyn Prior>, cfg: TmpdConfig) -> Self {
        Self { model, cfg, last: None, name: "tmpd", topo_vg: TopoVg::default() }
    }

    /// Topo-VG's best classes under the back-end's veto and budget (none where it finds none).
    fn topo_vg_candidates(&mut self, req: &PlanRequest, stop: &StopCondition) -> Result<Vec<Vec<Vec2>>, PlanError> {
        if self.cfg.candidates == Candidates::Diffusion {
            return Ok(Vec::new());
        }
        let b = &self.cfg.backend;
        self.topo_vg.cfg = TopoVgConfig {
            threshold: b.threshold,
            veto: b.veto,
            tether_length: b.tether_length,
            ..TopoVgConfig::default()
        };
        match self.topo_vg.plan_classes(req, stop, self.cfg.topo_vg_classes) {
            Ok(found) => Ok(found
                .into_iter()
                .map(|o| o.path)
                .filter(|p| p.windows(2).all(|w| req.scene.segment_is_free(w[0], w[1], req.robot_radius)))
                .collect()),
            Err(PlanError::SearchExhausted { .. } | PlanError::Timeout { .. }) => Ok(Vec::new()),
            Err(e) => Err(e),
        }
    }
}

impl Planner for TmpdPlanner {
    fn name(&self) -> &'static str {
        self.name
    }

    fn settings(&self) -> serde_json::Value {
        serde_json::to_value(&self.cfg).unwrap_or_default()
    }

    fn plan(&mut self, req: &PlanRequest, stop: &StopCondition, rng: &mut dyn Rng) -> Result<PlanOutcome, PlanError> {
        req.validate()?;
        let clock = stop.start();
        let own;
        let tether = match req.tether {
            Some(t) => t,
            None => {
                own = TetherState::new(Arc::new(FreeSpace::new(req.scene)?), req.start)?;
                &own
            }
        };
        // Retries (ours, not the paper's), also when every candidate fails the veto: the pool grows
        // by a hot batch. With `unwind`, every retry but a first one for want of a free sample is
        // made of paths that first retrace the tether ([`retrace_prefixes`]): backing up along its
        // own history also lets the robot approach a goal it found no way to from another side.
        let topo_vg = self.topo_vg_candidates(req, stop)?;
        let mut batch = Batch::default();
        let (sampler, unwind) = (&self.cfg.sampler, self.cfg.unwind);
        batch.draw(
            &*self.model,
            sampler,
            req,
            &first_prefixes(tether, req, sampler.samples, if unwind { sampler.first_unwind } else { 0 }),
            rng,
        )?;
        let (candidates, selection) = loop {
            let candidates: Vec<Vec<Vec2>> =
                batch.free.iter().map(|&i| batch.samples[i].clone()).chain(topo_vg.iter().cloned()).collect();
            let selection = backend::select(tether, &candidates, &self.cfg.backend)?;
            let spent = batch.retries() >= sampler.retries;
            match selection {
                Some(selection) if selection.tangle_free || spent => break (candidates, selection),
                None if spent => return Err(batch.no_free_sample()),
                selection if clock.should_stop_now(batch.batches) => {
                    // The back-end's fallback (best-scored, tangling) is the best so far.
                    let best = selection.map(|s| candidates[s.candidate].clone());
                    return Err(batch.timeout(best, &clock));
                }
                _ => {}
            }
            let plain = candidates.is_empty() && batch.retries() == 0;
            let prefixes =
                if unwind && !plain { retrace_prefixes(tether, req.scene, req.robot_radius) } else { vec![] };
            batch.draw(&*self.model, sampler, req, &prefixes, rng)?;
        };
        let path = candidates[selection.candidate].clone();
        let tangle_free = Some(selection.tangle_free);
        let stats = PlanStats {
            retraced: Some(batch.retraced),
            classes: Some(selection.classes.len()),
            classes_evaluated: Some(selection.evaluated),
            ..batch.stats(&clock)
        };
        let stats = match self.cfg.candidates {
            Candidates::Diffusion => stats,
            Candidates::DiffusionTopoVg => PlanStats {
                topo_vg_candidates: Some(topo_vg.len()),
                chose_topo_vg: Some(selection.candidate >= batch.free.len()),
                ..stats
            },
        };
        let Batch { samples, free, .. } = batch;
        self.last = Some(TmpdDecision { samples, free, topo_vg, selection });
        Ok(PlanOutcome { path, stats, tangle_free })
    }
}

/// The prefixes of a first batch of `samples` with `unwind` of them unwinding
/// ([`SamplerConfig::first_unwind`]): the robot's position alone for the others. None (a plain
/// batch) where there is nothing to unwind.
fn first_prefixes(tether: &TetherState, req: &PlanRequest, samples: usize, unwind: usize) -> Vec<Vec<Vec2>> {
    let retrace = if unwind > 0 { retrace_prefixes(tether, req.scene, req.robot_radius) } else { Vec::new() };
    if retrace.is_empty() {
        return Vec::new();
    }
    let direct = samples.saturating_sub(unwind);
    (0..samples)
        .map(|i| if i < direct { vec![req.start] } else { retrace[(i - direct) % retrace.len()].clone() })
        .collect()
}

/// Beginnings of paths that unwind the tether, for TMPD's retry batches (every candidate so far
/// tangles it, or none is collision-free): the executed history walked back from the robot by
/// 1/8, 2/8, … of the last `RETRACE` metres (or all of it, when shorter). A path that retraces the
/// history to a point and goes on to the goal from there unwinds everything the tether wrapped
/// after that point — the turn the tether-blind prior rarely samples, since it is longer than the
/// direct routes. The history was executed collision-free, so each prefix is too (checked again
/// with its sample).
pub fn retrace_prefixes(tether: &TetherState, scene: &tmpd_geom::Scene, radius: f64) -> Vec<Vec<Vec2>> {
    const RETRACE: f64 = 2.0;
    const PREFIXES: usize = 8;
    let history = tether.history();
    let total = polyline_length(history).min(RETRACE);
    let mut out = Vec::new();
    let (mut walked, mut prefix) = (0.0, vec![tether.end()]);
    for w in history.windows(2).rev() {
        walked += w[1].dist(w[0]);
        prefix.push(w[0]);
        let next = (out.len() + 1) as f64 * total / PREFIXES as f64;
        if walked >= next - 1e-12 && scene.point_is_free(w[0], radius) {
            out.push(prefix.clone());
            if out.len() == PREFIXES {
                break;
            }
        }
    }
    out
}
