//! The sampling loop against an exact denoiser: for data made of a few fixed trajectories the
//! optimal ε-predictor is known in closed form, so the sampler must return those trajectories
//! (and all of them, in proportion), and guidance must push them out of obstacles.
#![allow(clippy::unwrap_used)]

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tmpd_diffusion::{
    Denoiser, DiffusionError, NoiseSchedule, Normalizer, SampleRequest, SamplerConfig, ScheduleConfig, sample,
    sample_batch,
};
use tmpd_geom::{Bounds, Obstacle, Scene, Vec2};

/// The Bayes-optimal ε̂ for data uniformly drawn from `modes` (normalised trajectories).
struct Oracle {
    modes: Vec<Vec<f64>>,
    schedule: NoiseSchedule,
    h: usize,
}

impl Denoiser for Oracle {
    fn horizon(&self) -> usize {
        self.h
    }
    fn predict_noise(&self, x: &[f32], batch: usize, t: usize) -> Result<Vec<f32>, DiffusionError> {
        let ab = self.schedule.alpha_bars[t];
        let n = self.h * 2;
        let mut out = Vec::with_capacity(x.len());
        for i in 0..batch {
            let xi: Vec<f64> = x[i * n..(i + 1) * n].iter().map(|&v| v as f64).collect();
            let logw: Vec<f64> = self
                .modes
                .iter()
                .map(|m| -xi.iter().zip(m).map(|(a, b)| (a - ab.sqrt() * b).powi(2)).sum::<f64>() / (2.0 * (1.0 - ab)))
                .collect();
            let top = logw.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let w: Vec<f64> = logw.iter().map(|l| (l - top).exp()).collect();
            let z: f64 = w.iter().sum();
            for k in 0..n {
                let mean: f64 = self.modes.iter().zip(&w).map(|(m, wi)| m[k] * wi / z).sum();
                out.push(((xi[k] - ab.sqrt() * mean) / (1.0 - ab).sqrt()) as f32);
            }
        }
        Ok(out)
    }
}

fn arc(h: usize, bulge: f64) -> Vec<Vec2> {
    (0..h)
        .map(|i| {
            let s = i as f64 / (h - 1) as f64;
            Vec2::new(-0.8 + 1.6 * s, bulge * (std::f64::consts::PI * s).sin())
        })
        .collect()
}

fn setup(modes: &[Vec<Vec2>]) -> (Oracle, Normalizer) {
    let norm = Normalizer { min: [-1.0, -1.0], max: [1.0, 1.0] };
    let h = modes[0].len();
    let modes = modes.iter().map(|m| m.iter().flat_map(|p| norm.normalize(*p)).collect()).collect();
    (Oracle { modes, schedule: NoiseSchedule::exponential(&ScheduleConfig::default()), h }, norm)
}

fn empty_scene() -> Scene {
    Scene::new(Bounds::square(1.0), vec![])
}

fn max_dev(a: &[Vec2], b: &[Vec2]) -> f64 {
    a.iter().zip(b).map(|(p, q)| p.dist(*q)).fold(0.0, f64::max)
}

#[test]
fn an_exact_denoiser_reproduces_its_data_in_both_schedules() {
    let (up, down) = (arc(64, 0.4), arc(64, -0.4));
    let (oracle, norm) = setup(&[up.clone(), down.clone()]);
    let scene = empty_scene();
    let req = SampleRequest { scene: &scene, robot_radius: 0.05, start: up[0], goal: up[63], starts: &[] };
    for cfg in [SamplerConfig::mpd(), SamplerConfig::tmpd()] {
        let cfg = SamplerConfig { guide_fraction: 0.0, ..cfg };
        let out = sample(&oracle, &oracle.schedule, &norm, &req, &cfg, &mut ChaCha8Rng::seed_from_u64(1)).unwrap();
        assert_eq!(out.len(), cfg.samples);
        let n_up = out.iter().filter(|s| max_dev(s, &up) < 1e-3).count();
        let n_down = out.iter().filter(|s| max_dev(s, &down) < 1e-3).count();
        assert_eq!(n_up + n_down, cfg.samples, "every sample is one of the data trajectories");
        assert!(n_up >= cfg.samples / 5 && n_down >= cfg.samples / 5, "both modes appear: {n_up} / {n_down}");
        assert!(out.iter().all(|s| s[0] == req.start && s[63] == req.goal));
    }
}

/// The optimal ε̂ for Gaussian data N(mean, s² I): the posterior mean of x₀ follows x_t in part,
/// as a trained network does, so guidance is not undone at the next step.
struct Gaussian {
    mean: Vec<f64>,
    s: f64,
    schedule: NoiseSchedule,
}

impl Denoiser for Gaussian {
    fn horizon(&self) -> usize {
        self.mean.len() / 2
    }
    fn predict_noise(&self, x: &[f32], _batch: usize, t: usize) -> Result<Vec<f32>, DiffusionError> {
        let ab = self.schedule.alpha_bars[t];
        let var = ab * self.s * self.s + 1.0 - ab;
        Ok(x.iter()
            .enumerate()
            .map(|(k, &v)| {
                let m = self.mean[k % self.mean.len()];
                let x0 = m + ab.sqrt() * self.s * self.s / var * (v as f64 - ab.sqrt() * m);
                ((v as f64 - ab.sqrt() * x0) / (1.0 - ab).sqrt()) as f32
            })
            .collect())
    }
}

/// A Gaussian denoiser around a straight path, and a scene with a circle across that path (one the
/// "model" never saw).
fn straight_through_a_circle() -> (Vec<Vec2>, Gaussian, Normalizer, Scene) {
    let straight = arc(64, 0.0);
    let (oracle, norm) = setup(std::slice::from_ref(&straight));
    let oracle = Gaussian { mean: oracle.modes[0].clone(), s: 0.1, schedule: oracle.schedule };
    let mut scene = empty_scene();
    scene.obstacles.push(Obstacle::circle(Vec2::new(0.0, 0.0), 0.1));
    (straight, oracle, norm, scene)
}

#[test]
fn guidance_pushes_samples_out_of_unseen_obstacles() {
    let (straight, oracle, norm, scene) = straight_through_a_circle();
    let req = SampleRequest { scene: &scene, robot_radius: 0.05, start: straight[0], goal: straight[63], starts: &[] };
    let clearance = |t: &[Vec2]| t.iter().map(|p| scene.sdf(*p, 0.05).0).fold(f64::INFINITY, f64::min);
    assert!(clearance(&straight) < -0.1);
    for cfg in [SamplerConfig::mpd(), SamplerConfig::tmpd()] {
        // The guidance alone (the repair is tested below).
        let cfg = SamplerConfig { repair_steps: 0, ..cfg };
        let free = sample(
            &oracle,
            &oracle.schedule,
            &norm,
            &req,
            &SamplerConfig { guide_fraction: 0.0, ..cfg.clone() },
            &mut ChaCha8Rng::seed_from_u64(2),
        )
        .unwrap();
        let guided = sample(&oracle, &oracle.schedule, &norm, &req, &cfg, &mut ChaCha8Rng::seed_from_u64(2)).unwrap();
        let mean = |v: &[Vec<Vec2>]| v.iter().map(|t| clearance(t)).sum::<f64>() / v.len() as f64;
        assert!(mean(&guided) > mean(&free) + 0.02, "{} vs {}", mean(&guided), mean(&free));
        // Same seed, same samples.
        let again = sample(&oracle, &oracle.schedule, &norm, &req, &cfg, &mut ChaCha8Rng::seed_from_u64(2)).unwrap();
        assert_eq!(again, guided);
    }
}

#[test]
fn the_repair_makes_colliding_samples_collision_free() {
    let (straight, oracle, norm, scene) = straight_through_a_circle();
    let req = SampleRequest { scene: &scene, robot_radius: 0.05, start: straight[0], goal: straight[63], starts: &[] };
    let is_free = |t: &[Vec2]| t.windows(2).all(|w| scene.segment_is_free(w[0], w[1], 0.05));
    let unguided = SamplerConfig { guide_fraction: 0.0, final_steps: 0, ..SamplerConfig::mpd() };
    let count = |cfg: &SamplerConfig| {
        let s = sample(&oracle, &oracle.schedule, &norm, &req, cfg, &mut ChaCha8Rng::seed_from_u64(4)).unwrap();
        (s.iter().filter(|t| is_free(t)).count(), s)
    };
    let (before, _) = count(&SamplerConfig { repair_steps: 0, ..unguided.clone() });
    let (after, repaired) = count(&SamplerConfig { repair_steps: 200, ..unguided });
    assert_eq!(before, 0, "the oracle's samples all cross the obstacle");
    assert!(after >= repaired.len() / 2, "{after} of {} repaired", repaired.len());
    for t in &repaired {
        assert_eq!((t[0], t[63]), (straight[0], straight[63]), "the endpoints stay put");
    }
}

#[test]
fn bad_predictions_and_configs_are_errors() {
    struct Broken;
    impl Denoiser for Broken {
        fn horizon(&self) -> usize {
            8
        }
        fn predict_noise(&self, x: &[f32], _: usize, _: usize) -> Result<Vec<f32>, DiffusionError> {
            Ok(vec![f32::NAN; x.len()])
        }
    }
    let scene = empty_scene();
    let norm = Normalizer { min: [-1.0, -1.0], max: [1.0, 1.0] };
    let schedule = NoiseSchedule::exponential(&ScheduleConfig::default());
    let req = SampleRequest {
        scene: &scene,
        robot_radius: 0.05,
        start: Vec2::new(-0.5, 0.0),
        goal: Vec2::new(0.5, 0.0),
        starts: &[],
    };
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    assert!(matches!(
        sample(&Broken, &schedule, &norm, &req, &SamplerConfig::mpd(), &mut rng),
        Err(DiffusionError::NonFinitePrediction { step: 24 })
    ));
    let none = SamplerConfig { samples: 0, ..SamplerConfig::mpd() };
    assert!(matches!(
        sample(&Broken, &schedule, &norm, &req, &none, &mut rng),
        Err(DiffusionError::InvalidConfig { field: "samples", .. })
    ));
    struct Short;
    impl Denoiser for Short {
        fn horizon(&self) -> usize {
            8
        }
        fn predict_noise(&self, x: &[f32], _: usize, _: usize) -> Result<Vec<f32>, DiffusionError> {
            Ok(vec![0.0; x.len() - 1])
        }
    }
    let one = SamplerConfig { samples: 1, ..SamplerConfig::mpd() };
    assert!(matches!(
        sample(&Short, &schedule, &norm, &req, &one, &mut rng),
        Err(DiffusionError::PredictionShape { expected: 16, found: 15 })
    ));
}

#[test]
fn a_retry_batch_is_hotter_and_guided_earlier() {
    let tmpd = SamplerConfig::tmpd();
    let hot = tmpd.retry_schedule();
    assert_eq!((hot.noise_scale, hot.guide_fraction), (tmpd.retry_noise_scale, tmpd.retry_guide_fraction));
    assert_eq!(SamplerConfig { noise_scale: tmpd.noise_scale, guide_fraction: tmpd.guide_fraction, ..hot }, tmpd);
    // Never guided later than the first batch.
    let early = SamplerConfig { guide_fraction: 0.9, ..SamplerConfig::mpd() };
    assert_eq!(early.retry_schedule().guide_fraction, 0.9);
}

/// The papers' DDPM loop written out from the math (ε̂ → clamped x̂₀ → posterior mean, guidance on
/// t < guide_fraction · T, noise `noise_scale · σ_t`, inpainting, then the final refinements), as a
/// reference for the few-step sampler at the full subsequence.
fn ddpm_reference(
    model: &dyn Denoiser,
    schedule: &NoiseSchedule,
    norm: &Normalizer,
    req: &SampleRequest,
    cfg: &SamplerConfig,
    rng: &mut ChaCha8Rng,
) -> Vec<Vec<Vec2>> {
    let (b, h) = (cfg.samples, model.horizon());
    let (s, g) = (norm.normalize(req.start), norm.normalize(req.goal));
    let inpaint = |x: &mut [f64]| {
        for i in 0..b {
            x[i * h * 2..i * h * 2 + 2].copy_from_slice(&s);
            x[(i * h + h - 1) * 2..(i * h + h) * 2].copy_from_slice(&g);
        }
    };
    let mut x: Vec<f64> = (0..b * h * 2).map(|_| tmpd_diffusion::standard_normal(rng)).collect();
    inpaint(&mut x);
    let t_max = schedule.len();
    let steps: Vec<(usize, bool)> =
        (0..t_max).rev().map(|t| (t, false)).chain(std::iter::repeat_n((0, true), cfg.final_steps)).collect();
    for (t, final_step) in steps {
        let xf: Vec<f32> = x.iter().map(|&v| v as f32).collect();
        let eps = model.predict_noise(&xf, b, t).unwrap();
        let mut mu: Vec<f64> =
            x.iter().zip(&eps).map(|(&xt, &e)| schedule.reverse_mean(t, xt, e as f64, final_step)).collect();
        if (t as f64) < cfg.guide_fraction * t_max as f64 {
            for tr in mu.chunks_mut(h * 2) {
                for _ in 0..cfg.guide_steps {
                    let world: Vec<Vec2> = (0..h).map(|j| norm.unnormalize([tr[2 * j], tr[2 * j + 1]])).collect();
                    let mut grad = vec![Vec2::default(); h];
                    tmpd_diffusion::guidance::guidance_gradient(
                        req.scene,
                        req.robot_radius,
                        &cfg.costs,
                        &world,
                        &mut grad,
                    );
                    for (j, gj) in grad.iter().enumerate() {
                        tr[2 * j] -= gj.x * norm.scale()[0];
                        tr[2 * j + 1] -= gj.y * norm.scale()[1];
                    }
                }
            }
        }
        let sigma = if final_step { 0.0 } else { cfg.noise_scale * schedule.posterior_variance(t).sqrt() };
        x = mu;
        if sigma > 0.0 {
            for v in &mut x {
                *v += sigma * tmpd_diffusion::standard_normal(rng);
            }
        }
        inpaint(&mut x);
    }
    (0..b)
        .map(|i| {
            let mut tr: Vec<Vec2> =
                (0..h).map(|j| norm.unnormalize([x[(i * h + j) * 2], x[(i * h + j) * 2 + 1]])).collect();
            tr[0] = req.start;
            tr[h - 1] = req.goal;
            tr
        })
        .collect()
}

#[test]
fn at_the_full_subsequence_the_few_step_sampler_is_the_ddpm_sampler() {
    let (straight, oracle, norm, scene) = straight_through_a_circle();
    let req = SampleRequest { scene: &scene, robot_radius: 0.05, start: straight[0], goal: straight[63], starts: &[] };
    for cfg in [SamplerConfig::paper_mpd(), SamplerConfig::paper_tmpd()] {
        let cfg = SamplerConfig { samples: 12, ..cfg };
        let reference = ddpm_reference(&oracle, &oracle.schedule, &norm, &req, &cfg, &mut ChaCha8Rng::seed_from_u64(7));
        for k in [0, 25] {
            let few = SamplerConfig { denoise_steps: k, step_power: 2.0, ..cfg.clone() };
            let out = sample(&oracle, &oracle.schedule, &norm, &req, &few, &mut ChaCha8Rng::seed_from_u64(7)).unwrap();
            assert_eq!(out, reference, "denoise_steps {k}: the same samples, bit for bit");
        }
    }
}

/// Counts the network evaluations of a denoiser.
struct Counting<'a>(&'a dyn Denoiser, std::sync::atomic::AtomicUsize);

impl Denoiser for Counting<'_> {
    fn horizon(&self) -> usize {
        self.0.horizon()
    }
    fn predict_noise(&self, x: &[f32], batch: usize, t: usize) -> Result<Vec<f32>, DiffusionError> {
        self.1.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        self.0.predict_noise(x, batch, t)
    }
}

#[test]
fn a_few_step_sampler_reproduces_the_data_in_as_many_evaluations_as_it_says() {
    let (up, down) = (arc(64, 0.4), arc(64, -0.4));
    let (oracle, norm) = setup(&[up.clone(), down.clone()]);
    let scene = empty_scene();
    let req = SampleRequest { scene: &scene, robot_radius: 0.05, start: up[0], goal: up[63], starts: &[] };
    for (k, eta, finals) in [(4, 1.0, None), (6, 0.0, Some(0)), (10, 0.5, Some(3)), (3, 1.0, Some(99))] {
        let cfg = SamplerConfig {
            denoise_steps: k,
            eta,
            final_evaluations: finals,
            step_power: 1.5,
            guide_fraction: 0.0,
            ..SamplerConfig::tmpd()
        };
        let counting = Counting(&oracle, 0.into());
        let out = sample(&counting, &oracle.schedule, &norm, &req, &cfg, &mut ChaCha8Rng::seed_from_u64(3)).unwrap();
        let evaluations = counting.1.into_inner();
        assert_eq!(evaluations, cfg.evaluations(&oracle.schedule));
        assert_eq!(evaluations, k + finals.map_or(cfg.final_steps, |n| n.min(cfg.final_steps)));
        let n_up = out.iter().filter(|s| max_dev(s, &up) < 1e-3).count();
        let n_down = out.iter().filter(|s| max_dev(s, &down) < 1e-3).count();
        assert_eq!(n_up + n_down, cfg.samples, "k {k}, η {eta}: every sample is a data trajectory");
        if eta > 0.0 {
            assert!(n_up >= cfg.samples / 5 && n_down >= cfg.samples / 5, "k {k}: both modes: {n_up} / {n_down}");
        }
        let again = sample(&oracle, &oracle.schedule, &norm, &req, &cfg, &mut ChaCha8Rng::seed_from_u64(3)).unwrap();
        assert_eq!(again, out, "k {k}: same seed, same samples");
    }
    // The papers' schedules: T + final_steps evaluations.
    let schedule = &oracle.schedule;
    assert_eq!(SamplerConfig::paper_tmpd().evaluations(schedule), 35);
    assert_eq!(SamplerConfig::paper_mpd().evaluations(schedule), 30);
}

#[test]
fn a_few_step_sampler_keeps_the_guidance_of_the_steps_it_skips() {
    let (straight, oracle, norm, scene) = straight_through_a_circle();
    let req = SampleRequest { scene: &scene, robot_radius: 0.05, start: straight[0], goal: straight[63], starts: &[] };
    let clearance = |t: &[Vec2]| t.iter().map(|p| scene.sdf(*p, 0.05).0).fold(f64::INFINITY, f64::min);
    let mean = |v: &[Vec<Vec2>]| v.iter().map(|t| clearance(t)).sum::<f64>() / v.len() as f64;
    let cfg = SamplerConfig { repair_steps: 0, denoise_steps: 5, final_evaluations: Some(0), ..SamplerConfig::mpd() };
    let run = |cfg: &SamplerConfig| {
        sample(&oracle, &oracle.schedule, &norm, &req, cfg, &mut ChaCha8Rng::seed_from_u64(2)).unwrap()
    };
    let unguided = run(&SamplerConfig { guide_fraction: 0.0, ..cfg.clone() });
    let guided = run(&cfg);
    assert!(mean(&guided) > mean(&unguided) + 0.02, "{} vs {}", mean(&guided), mean(&unguided));
}

#[test]
fn the_early_stop_ends_the_final_refinements_once_enough_samples_are_clear() {
    let (straight, oracle, norm, scene) = straight_through_a_circle();
    let req = SampleRequest { scene: &scene, robot_radius: 0.05, start: straight[0], goal: straight[63], starts: &[] };
    let run = |cfg: &SamplerConfig| {
        let counting = Counting(&oracle, 0.into());
        let out =
            sample_batch(&counting, &oracle.schedule, &norm, &req, cfg, &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
        assert_eq!(out.evaluations, counting.1.into_inner(), "it counts what it evaluates");
        out
    };
    let base = SamplerConfig { repair_steps: 0, ..SamplerConfig::tmpd() };
    let network_finals = base.final_evaluations.unwrap();
    // Off (the default), or never reached: every refinement runs, the same samples as before.
    let off = run(&base);
    assert_eq!((off.final_steps, off.evaluations), (base.final_steps, base.evaluations(&oracle.schedule)));
    let never = run(&SamplerConfig { early_stop: base.samples + 1, ..base.clone() });
    assert_eq!(never.trajectories, off.trajectories);
    assert_eq!(never.final_steps, base.final_steps);
    // Unguided, every sample crosses the circle: none is ever clear, nothing stops.
    let unguided = SamplerConfig { guide_fraction: 0.0, early_stop: 1, ..base.clone() };
    assert_eq!(run(&unguided).final_steps, base.final_steps);
    // On an empty scene every guided sample is clear from the start: no refinement runs, and the
    // batch makes only the reverse process's evaluations.
    let empty = empty_scene();
    let open = SampleRequest { scene: &empty, ..req };
    let cfg = SamplerConfig { early_stop: 1, ..base.clone() };
    let counting = Counting(&oracle, 0.into());
    let out = sample_batch(&counting, &oracle.schedule, &norm, &open, &cfg, &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
    assert_eq!(out.final_steps, 0);
    assert_eq!(out.evaluations, cfg.evaluations(&oracle.schedule) - network_finals);
    // Around the circle: the guidance clears samples during the refinements, and a batch asking
    // for a few clear ones stops before the end, with no more evaluations than it has refinements.
    let early = run(&SamplerConfig { early_stop: 2, ..base.clone() });
    assert!(early.final_steps < base.final_steps, "stopped at {}", early.final_steps);
    assert!(early.evaluations <= base.evaluations(&oracle.schedule));
    let again = run(&SamplerConfig { early_stop: 2, ..base.clone() });
    assert_eq!(again.trajectories, early.trajectories, "same seed, same samples");
}
