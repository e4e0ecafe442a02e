//! Guided diffusion sampling: one loop, driven by a [`SamplerConfig`] — MPD's schedule and TMPD's
//! "thermodynamic" one (paper Sec. IV-A) are two values of it, not two loops, and so is our few-step
//! sampler (a subsequence of the T steps, DDIM's family of reverse steps).
//!
//! Each denoising step predicts ε, forms x̂₀ (clamped to [-1, 1]) and the mean of the step to the
//! next kept t (for the full subsequence and η = 1, DDPM's posterior mean); on guided steps the
//! mean takes `guide_steps` gradient steps on the costs of the *test* scene per training step it
//! stands for; then noise `noise_scale · η · σ` is added and the start and goal are inpainted.
//! After the reverse process, `final_steps` noise-free refinements at t = 0 follow.

use crate::guidance::{CostConfig, Guidance};
use crate::{DiffusionError, NoiseSchedule, Normalizer};
use rand::{Rng, RngExt};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use tmpd_geom::{Scene, Vec2, resample_polyline};

/// The network as the sampler sees it: predicts the noise of a batch.
pub trait Denoiser {
    /// Waypoints per trajectory.
    fn horizon(&self) -> usize;
    /// ε̂ for `x` (`[batch, horizon, 2]`, row-major, normalised) at diffusion step `t`.
    fn predict_noise(&self, x: &[f32], batch: usize, t: usize) -> Result<Vec<f32>, DiffusionError>;
}

/// A prior as the planners see it: the network with its schedule and normaliser — a trained
/// [`crate::DiffusionModel`], or a scripted one (the planner tests use a prior that predicts
/// straight lines, so that a query fails on cue).
pub trait Prior: Denoiser + Send + Sync {
    /// The noise schedule it was trained with.
    fn schedule(&self) -> &NoiseSchedule;
    /// World ↔ model coordinates.
    fn normalizer(&self) -> &Normalizer;
}

/// A sampling schedule. `samples` to `final_steps` are the method's own: [`SamplerConfig::mpd`]
/// sets MPD's reference values, [`SamplerConfig::tmpd`] the TMPD paper's. `repair_steps`,
/// `retries`, `retry_noise_scale` and `retry_guide_fraction` are ours, on in both presets;
/// `repair_steps = retries = 0` gives the papers' samplers exactly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SamplerConfig {
    /// Trajectories sampled together (`N_samples`).
    pub samples: usize,
    /// Multiplier of the posterior standard deviation (MPD 0.5; TMPD's σ_extra 0.8).
    pub noise_scale: f64,
    /// Guidance acts on steps `t < guide_fraction · T` (MPD: t ≤ 6; TMPD's τ_guide 0.1).
    pub guide_fraction: f64,
    /// Gradient steps per guided denoising step (MPD 5; TMPD's n_guide 10).
    pub guide_steps: usize,
    /// Noise-free refinements at t = 0 after the T steps (MPD 5; TMPD 10).
    pub final_steps: usize,
    /// Ours, not the paper's: a sample that still collides is resampled evenly by arc length (the
    /// network bunches waypoints mid-path and leaves long end segments that cut corners) and gets
    /// up to this many more cost-gradient steps, without the network, until it is collision-free.
    /// 0 = the paper's schedules exactly.
    pub repair_steps: usize,
    /// Ours, not the paper's: fresh batches the planners draw while no sample so far is
    /// collision-free (most failures are samples routed through gaps too narrow for the robot,
    /// between obstacles the model never saw; new noise can route them elsewhere) and, for TMPD,
    /// while every candidate so far fails the tangle veto. On the hardest queries most hot batches
    /// hold no free sample, so a few retries are not enough; retries run only where the first
    /// batch failed, so a query the first batch solves pays nothing for them. 0 = the paper.
    pub retries: usize,
    /// Ours: the noise multiplier of the retry batches. A retry runs where the first batch found
    /// no free (or no tangle-free) sample, i.e. where the prior's usual routes are blocked; hotter
    /// noise spreads the samples over more routes (how the default was chosen:
    /// `docs/results.md`, Table III).
    pub retry_noise_scale: f64,
    /// Ours: retry batches are guided from `max(guide_fraction, retry_guide_fraction) · T` down
    /// (guided early, the network re-routes a sample around an obstacle instead of through it).
    pub retry_guide_fraction: f64,
    /// Ours (issue 17): network evaluations of the reverse process, a subsequence of the T
    /// training steps ([`NoiseSchedule::subsequence`]) walked by [`NoiseSchedule::skip_coefficients`];
    /// each kept step takes the guidance of the steps it skips. 0 = all T (the papers' DDPM).
    pub denoise_steps: usize,
    /// Ours: how the kept steps bunch towards t = 0 (1 = evenly spaced in t).
    pub step_power: f64,
    /// Ours: the reverse process's stochasticity η (1 = ancestral DDPM, the papers'; 0 =
    /// deterministic DDIM). The added noise is `noise_scale · η · σ` of the skip.
    pub eta: f64,
    /// Ours: how many of the final refinements (the first ones) evaluate the network; `None` =
    /// all (the papers'); the rest are guidance only. At t = 0 the network's correction
    /// `√(1/ᾱ₀ − 1) ε̂` is a full step to its x̂₀ (ε̂ is scaled by the 1 % noise it expects), so
    /// the first refinements pull the guided samples back onto the data; later ones mostly
    /// undo a little of the guidance.
    pub final_evaluations: Option<usize>,
    /// Ours (issue 17): the final refinements stop, network and guidance alike, once at least
    /// this many samples had every point the collision hinge checks (waypoints and interpolated
    /// points) clear of the obstacles and walls at their last guidance step: the batch then has
    /// its collision-free candidates, and what the remaining refinements would add is smoothing.
    /// 0 = never (the papers').
    pub early_stop: usize,
    /// Ours (issue 17), read by TMPD (MPD has no tether): samples of a step's first batch that
    /// start where a retrace prefix ends, as the unwinding retries' do, so that the first batch
    /// already holds paths that unwind the tether; the rest start at the robot. Nothing changes
    /// where there is no history to retrace. 0 = none (the paper's first batch).
    pub first_unwind: usize,
    /// Guidance costs.
    pub costs: CostConfig,
}

impl SamplerConfig {
    /// MPD's schedule exactly (reference README, "Guided sampling": 50 samples, noise × 0.5,
    /// guidance on t ≤ 6 with 5 gradient steps, 5 final steps; all 25 DDPM steps), with nothing
    /// of ours: the paper protocol's rows.
    pub fn paper_mpd() -> Self {
        Self {
            samples: 50,
            noise_scale: 0.5,
            guide_fraction: 7.0 / 25.0,
            guide_steps: 5,
            final_steps: 5,
            repair_steps: 0,
            retries: 0,
            retry_noise_scale: 1.8,
            retry_guide_fraction: 0.7,
            denoise_steps: 0,
            step_power: 1.0,
            eta: 1.0,
            final_evaluations: None,
            early_stop: 0,
            first_unwind: 0,
            costs: CostConfig::default(),
        }
    }

    /// TMPD's schedule exactly (paper Sec. IV-A: σ_extra = 0.8, τ_guide = 0.1, n_guide = 10,
    /// N_samples = 70; 10 final steps; all 25 DDPM steps), with nothing of ours.
    pub fn paper_tmpd() -> Self {
        Self {
            samples: 70,
            noise_scale: 0.8,
            guide_fraction: 0.1,
            guide_steps: 10,
            final_steps: 10,
            ..Self::paper_mpd()
        }
    }

    /// What we add to a paper's schedule: the repair, the retries, the few-step sampler and (for
    /// TMPD) unwinding samples in the first batch.
    fn with_ours(self) -> Self {
        Self {
            repair_steps: 50,
            retries: 8,
            denoise_steps: 8,
            step_power: 0.5,
            final_evaluations: Some(2),
            first_unwind: 16,
            ..self
        }
    }

    /// MPD's schedule with ours ([`Self::with_ours`]).
    pub fn mpd() -> Self {
        Self::paper_mpd().with_ours()
    }

    /// TMPD's schedule with ours ([`Self::with_ours`]).
    pub fn tmpd() -> Self {
        Self::paper_tmpd().with_ours()
    }

    /// Network evaluations of one batch under `schedule` (at most: see [`SamplerConfig::early_stop`]).
    pub fn evaluations(&self, schedule: &NoiseSchedule) -> usize {
        schedule.subsequence(self.denoise_steps, self.step_power).len() + self.final_network_steps()
    }

    /// Final refinements that evaluate the network.
    fn final_network_steps(&self) -> usize {
        self.final_evaluations.map_or(self.final_steps, |n| n.min(self.final_steps))
    }

    /// The schedule of a retry batch: this one, hotter and guided earlier.
    pub fn retry_schedule(&self) -> Self {
        Self {
            noise_scale: self.retry_noise_scale,
            guide_fraction: self.guide_fraction.max(self.retry_guide_fraction),
            ..self.clone()
        }
    }
}

impl Default for SamplerConfig {
    fn default() -> Self {
        Self::mpd()
    }
}

/// What to sample: a start/goal context on a test scene.
#[derive(Clone, Copy, Debug)]
pub struct SampleRequest<'a> {
    /// The scene whose costs guide the samples (not the training map).
    pub scene: &'a Scene,
    /// Robot radius of the collision cost.
    pub robot_radius: f64,
    /// Start (world).
    pub start: Vec2,
    /// Goal (world).
    pub goal: Vec2,
    /// Ours: sample `i` starts at `starts[i % len]` instead of `start` (TMPD's unwinding
    /// batches, [`crate::retrace_prefixes`]). Empty: all at `start`.
    pub starts: &'a [Vec2],
}

/// Standard normal sample (Box–Muller; deterministic for the RNG).
pub fn standard_normal(rng: &mut dyn Rng) -> f64 {
    let u1: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    let u2: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// One batch: its trajectories and what making them took.
#[derive(Clone, Debug)]
pub struct Sampled {
    /// World coordinates, `horizon` waypoints each, exactly from the start to the goal.
    pub trajectories: Vec<Vec<Vec2>>,
    /// Network evaluations made.
    pub evaluations: usize,
    /// Final refinements made (fewer than `final_steps` where [`SamplerConfig::early_stop`] ended them).
    pub final_steps: usize,
}

/// Samples `cfg.samples` trajectories (world coordinates, `horizon` waypoints each, exactly from
/// the start to the goal).
pub fn sample(
    model: &dyn Denoiser,
    schedule: &NoiseSchedule,
    norm: &Normalizer,
    req: &SampleRequest,
    cfg: &SamplerConfig,
    rng: &mut dyn Rng,
) -> Result<Vec<Vec<Vec2>>, DiffusionError> {
    sample_batch(model, schedule, norm, req, cfg, rng).map(|s| s.trajectories)
}

/// [`sample`], with what the batch took.
pub fn sample_batch(
    model: &dyn Denoiser,
    schedule: &NoiseSchedule,
    norm: &Normalizer,
    req: &SampleRequest,
    cfg: &SamplerConfig,
    rng: &mut dyn Rng,
) -> Result<Sampled, DiffusionError> {
    let (b, h) = (cfg.samples, model.horizon());
    if b == 0 {
        return Err(DiffusionError::invalid("samples", b, "at least one sample"));
    }
    if h < 2 {
        return Err(DiffusionError::invalid("horizon", h, "at least 2 waypoints (start and goal)"));
    }
    let g = norm.normalize(req.goal);
    let start_of = |i: usize| if req.starts.is_empty() { req.start } else { req.starts[i % req.starts.len()] };
    let starts: Vec<[f64; 2]> = (0..b).map(|i| norm.normalize(start_of(i))).collect();
    let inpaint = |x: &mut [f64]| {
        for (i, s) in starts.iter().enumerate() {
            x[i * h * 2..i * h * 2 + 2].copy_from_slice(s);
            x[(i * h + h - 1) * 2..(i * h + h) * 2].copy_from_slice(&g);
        }
    };
    let mut x: Vec<f64> = (0..b * h * 2).map(|_| standard_normal(rng)).collect();
    inpaint(&mut x);
    let t_max = schedule.len();
    // Guidance steps over the training steps `from..=to`.
    let guide = |from: usize, to: usize| {
        (from..=to).filter(|&u| (u as f64) < cfg.guide_fraction * t_max as f64).count() * cfg.guide_steps
    };
    // The kept steps, each with the step it goes to and the guidance of the steps it skips
    // (t → s replaces DDPM's steps t, t − 1, …, s + 1); then the final refinements at t = 0.
    let ts = schedule.subsequence(cfg.denoise_steps, cfg.step_power);
    let reverse = ts.iter().enumerate().map(|(i, &t)| {
        let s = ts.get(i + 1).copied();
        (t, Some(s), guide(s.map_or(0, |s| s + 1), t), true)
    });
    let finals = (0..cfg.final_steps).map(|k| (0, None, guide(0, 0), k < cfg.final_network_steps()));
    let scale = norm.scale();
    let guidance = Guidance::new(req.scene, req.robot_radius, &cfg.costs);
    let mut eps = vec![0.0f32; x.len()];
    // Per sample: every point the hinge checked clear at its last guidance step (the early stop).
    let mut clear = vec![false; b];
    let (mut evaluations, mut final_steps) = (0, 0);
    for (t, to, guide_steps, network) in reverse.chain(finals) {
        // `to`: the step a reverse step goes to (`Some(None)`: x₀); `None`: a final refinement.
        if to.is_none() {
            if cfg.early_stop > 0 && clear.iter().filter(|&&c| c).count() >= cfg.early_stop {
                break;
            }
            final_steps += 1;
        }
        if network {
            evaluations += 1;
            let xf: Vec<f32> = x.iter().map(|&v| v as f32).collect();
            eps = model.predict_noise(&xf, b, t)?;
            if eps.len() != x.len() {
                return Err(DiffusionError::PredictionShape { expected: x.len(), found: eps.len() });
            }
            if eps.iter().any(|e| !e.is_finite()) {
                return Err(DiffusionError::NonFinitePrediction { step: t });
            }
        }
        let skip = to.map(|s| schedule.skip_coefficients(t, s, cfg.eta));
        let mut mu: Vec<f64> = match skip {
            Some((a, bt, _)) => {
                let (c1, c2) = schedule.x0_coefficients(t);
                x.iter().zip(&eps).map(|(&xt, &e)| a * (c1 * xt - c2 * e as f64).clamp(-1.0, 1.0) + bt * xt).collect()
            }
            None if network => {
                x.iter().zip(&eps).map(|(&xt, &e)| schedule.reverse_mean(t, xt, e as f64, true)).collect()
            }
            None => x,
        };
        if guide_steps > 0 {
            // Samples are guided independently (no randomness): in parallel.
            mu.par_chunks_mut(h * 2).zip(clear.par_iter_mut()).for_each_init(
                || (vec![Vec2::default(); h], vec![Vec2::default(); h], (Vec::new(), Vec::new())),
                |(world, grad, scratch), (tr, clear)| {
                    for _ in 0..guide_steps {
                        for (j, w) in world.iter_mut().enumerate() {
                            *w = norm.unnormalize([tr[2 * j], tr[2 * j + 1]]);
                        }
                        *clear = guidance.gradient(world, grad, scratch).clearance >= 0.0;
                        // μ is in model space: chain-rule the world-space gradient.
                        for (j, gj) in grad.iter().enumerate() {
                            tr[2 * j] -= gj.x * scale[0];
                            tr[2 * j + 1] -= gj.y * scale[1];
                        }
                    }
                },
            );
        }
        let sigma = skip.map_or(0.0, |(_, _, var)| var.sqrt());
        x = mu;
        if sigma > 0.0 {
            for v in &mut x {
                *v += cfg.noise_scale * sigma * standard_normal(rng);
            }
        }
        inpaint(&mut x);
    }
    let trajectories = (0..b)
        .into_par_iter()
        .map(|i| {
            let mut tr: Vec<Vec2> =
                (0..h).map(|j| norm.unnormalize([x[(i * h + j) * 2], x[(i * h + j) * 2 + 1]])).collect();
            tr[0] = start_of(i);
            tr[h - 1] = req.goal;
            repair(req, cfg, &guidance, &mut tr);
            tr
        })
        .collect();
    Ok(Sampled { trajectories, evaluations, final_steps })
}

/// [`SamplerConfig::repair_steps`]: even arc-length spacing, then cost-gradient steps (world
/// space, the guidance's own step, shrinking) until the trajectory is collision-free.
fn repair(req: &SampleRequest, cfg: &SamplerConfig, guidance: &Guidance, tr: &mut Vec<Vec2>) {
    let free = |tr: &[Vec2]| tr.windows(2).all(|w| req.scene.segment_is_free(w[0], w[1], req.robot_radius));
    if cfg.repair_steps == 0 || free(tr) {
        return;
    }
    let (n, ends) = (tr.len(), (tr[0], tr[tr.len() - 1]));
    *tr = resample_polyline(tr, n);
    (tr[0], tr[n - 1]) = ends;
    let (mut grad, mut scratch) = (vec![Vec2::default(); tr.len()], (Vec::new(), Vec::new()));
    for k in 0..cfg.repair_steps {
        guidance.gradient(tr, &mut grad, &mut scratch);
        // The hinge's gradient has a constant size, so fixed steps oscillate by their own length
        // about the middle of a narrow passage; steps shrinking to a tenth let it settle there.
        let f = 1.0 - 0.9 * k as f64 / cfg.repair_steps as f64;
        for (q, g) in tr.iter_mut().zip(&grad) {
            *q = *q - *g * f;
        }
        if free(tr) {
            return;
        }
    }
}
