//! Lifelong tethered navigation (paper Sec. V-C): on a random benchmark scene, a robot tethered at
//! an anchor visits waypoints in turn; each planner plans each step from the current position
//! with the tether state, the step is executed and the tether updated.

use crate::error::Result;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use tmpd_diffusion::PlannerKind;
use tmpd_geom::{
    Scene, SceneGenConfig, TrialConfig, Vec2, base_map, derive_seed, polyline_length, random_scene, sample_trial,
};
use tmpd_plan::{PlanRequest, PlanStats, Planner, StopCondition, TopoVg, TopoVgConfig};
use tmpd_topo::{
    Barrier, CapstanVeto, DEFAULT_THRESHOLD, FreeSpace, TetherState, Veto, max_abs_winding_along, within_tether_length,
};

/// How trials are made and judged; the defaults are the paper's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LifelongConfig {
    /// Base map of the random scenes.
    pub map: String,
    /// Random scene generation.
    pub scene: SceneGenConfig,
    /// Anchor and waypoint sampling (its `waypoints`: 5 lifelong, 1 for the tether-free table).
    pub trial: TrialConfig,
    /// Tangle threshold `W_th`.
    pub threshold: f64,
    /// Φ of the reported topological energy.
    pub barrier: Barrier,
    /// Time limit of one planning step, in seconds.
    pub step_timeout_s: f64,
    /// Waypoints of the resampled path on which smoothness is measured.
    pub smoothness_points: usize,
    /// Tether length budget (issue 16; `None`: none, the paper's): given to every tethered
    /// planner, and each step is judged on whether its taut tether stayed within it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tether_length: Option<f64>,
    /// Which stream of scenes a seed draws (issue 17): 0, the lifelong benchmark's; `tmpd bench
    /// single` draws stream 1, so that Table I's queries come from other scenes than Table II's
    /// first steps.
    pub scenes: u64,
    /// The friction coefficient and tension ratio at which `results.json` reports the final
    /// tether's capstan ratio (issue 20; `tmpd bench --mu`, `--max-tension-ratio`): μ = 0.3, K = 5.
    pub capstan: CapstanVeto,
}

impl Default for LifelongConfig {
    fn default() -> Self {
        Self {
            map: "dense2d".into(),
            scene: SceneGenConfig::default(),
            trial: TrialConfig::default(),
            threshold: DEFAULT_THRESHOLD,
            barrier: Barrier::default(),
            step_timeout_s: 30.0,
            smoothness_points: 64,
            tether_length: None,
            scenes: 0,
            capstan: CapstanVeto::default(),
        }
    }
}

/// The scene and the anchor + waypoints of trial `i` of a run seeded with `seed` (the same for
/// every planner).
pub fn make_trial(cfg: &LifelongConfig, seed: u64, i: usize) -> Result<(Scene, Vec2, Vec<Vec2>)> {
    let seed = if cfg.scenes == 0 { seed } else { derive_seed(seed, u64::MAX - cfg.scenes) };
    let scene = random_scene(&base_map(&cfg.map)?, &cfg.scene, derive_seed(seed, 2 * i as u64));
    let trial = sample_trial(&scene, &cfg.trial, derive_seed(seed, 2 * i as u64 + 1))?;
    Ok((scene, trial.anchor, trial.waypoints))
}

/// One planning step as executed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// The planned path (empty when planning failed).
    pub path: Vec<[f64; 2]>,
    /// Planning time.
    pub time_s: f64,
    /// A path from the current position to the goal was found.
    pub reached: bool,
    /// It keeps the planner's robot radius clear of every obstacle (exact check).
    pub collision_free: bool,
    /// The taut tether of the whole executed history after this step is below `W_th`.
    pub tangle_free: bool,
    /// Its `max |W|`.
    pub max_abs_winding: f64,
    /// History ∪ every prefix of the path stayed below `W_th` too (issue 16: the paper checks
    /// only the end of a step). False in records written before this field.
    #[serde(default)]
    pub tangle_free_along: bool,
    /// `max |W_hist + W_prefix|` over the prefixes of the path, with the history before the step
    /// ([`max_abs_winding_along`]); the history's `max |W|` for a step that did not move. Absent
    /// in records written before this field.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_abs_winding_along: Option<f64>,
    /// The ground truth: the length of the shortest tangle-free path (Topo-VG, the paper's end
    /// veto) from this step's start and tether to its goal, at this planner's robot radius; absent
    /// for a step that was not planned or where no tangle-free path exists.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub optimal_length: Option<f64>,
    /// Length of the taut tether after this step (0 in records written before this field).
    #[serde(default)]
    pub tether_length: f64,
    /// The longest the taut tether got during this step
    /// ([`TetherState::max_taut_length_along`]); absent in records written before this field.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_tether_length_along: Option<f64>,
    /// Under a tether length budget: whether the tether stayed within it during this step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub within_tether_length: Option<bool>,
    /// What the planner reported doing (its [`PlanStats`]); absent for a failed step and in
    /// records written before this field.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stats: Option<PlanStats>,
    /// Why planning or execution failed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// One trial of one planner, self-contained (scene and waypoints included) so that anyone can
/// re-check it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialRecord {
    /// Trial index.
    pub trial: usize,
    /// Planner name.
    pub planner: PlannerKind,
    /// The run's seed.
    pub seed: u64,
    /// The scene (scene JSON).
    pub scene: serde_json::Value,
    /// The tether's anchor (the robot's start).
    pub anchor: [f64; 2],
    /// The goals in order.
    pub waypoints: Vec<[f64; 2]>,
    /// The robot radius the planner planned and was checked for.
    pub robot_radius: f64,
    /// The executed steps (fewer than the waypoints when one failed).
    pub steps: Vec<StepRecord>,
    /// Every waypoint reached without collision.
    pub reach: bool,
    /// Reached, and the tether never tangled.
    pub tangle_free: bool,
    /// Reached, and the tether never tangled at any instant: every step `tangle_free_along`.
    /// False in records written before this field.
    #[serde(default)]
    pub tangle_free_along: bool,
    /// `J_topo` of the final taut tether.
    pub topo_energy: f64,
    /// Under a tether length budget: reached, and the tether never got longer than the budget.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub within_tether_length: Option<bool>,
}

fn xy(p: Vec2) -> [f64; 2] {
    [p.x, p.y]
}

/// The path as points.
pub fn points(path: &[[f64; 2]]) -> Vec<Vec2> {
    path.iter().map(|p| Vec2::new(p[0], p[1])).collect()
}

/// Runs trial `i` with one planner; `observe(step, planner, tether before the step)` sees each
/// step's planner after it planned successfully (for figures).
pub fn run_trial<P: Planner + ?Sized>(
    cfg: &LifelongConfig,
    seed: u64,
    i: usize,
    kind: PlannerKind,
    planner: &mut P,
    observe: &mut dyn FnMut(usize, &P, &TetherState),
) -> Result<TrialRecord> {
    let (scene, anchor, waypoints) = make_trial(cfg, seed, i)?;
    let space = Arc::new(FreeSpace::new(&scene)?);
    let mut tether = TetherState::new(space, anchor)?;
    let radius = kind.benchmark_robot_radius();
    let (veto, centers) = (Veto::new(cfg.threshold), tether.space().centers().to_vec());
    let mut optimum = TopoVg::new(TopoVgConfig {
        threshold: cfg.threshold,
        tether_length: cfg.tether_length,
        ..TopoVgConfig::default()
    });
    let mut steps = Vec::new();
    let mut position = anchor;
    for (k, &goal) in waypoints.iter().enumerate() {
        let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(derive_seed(seed, i as u64), k as u64));
        let req = PlanRequest { scene: &scene, robot_radius: radius, start: position, goal, tether: Some(&tether) };
        let t0 = std::time::Instant::now();
        let result = planner.plan(&req, &StopCondition::time(cfg.step_timeout_s), &mut rng);
        let time_s = t0.elapsed().as_secs_f64();
        let (path, stats) = match result {
            Ok(out) => (out.path, out.stats),
            Err(e) => {
                let (tangle_free, max_abs_winding) = (!tether.is_tangled(cfg.threshold), tether.max_abs_winding());
                let length = tether.taut_length();
                steps.push(StepRecord {
                    path: Vec::new(),
                    time_s,
                    reached: false,
                    collision_free: true,
                    tangle_free,
                    max_abs_winding,
                    // The robot did not move: the tether stays as it was.
                    tangle_free_along: tangle_free,
                    max_abs_winding_along: Some(max_abs_winding),
                    optimal_length: None,
                    tether_length: length,
                    max_tether_length_along: Some(length),
                    within_tether_length: cfg.tether_length.map(|_| within_tether_length(cfg.tether_length, length)),
                    stats: None,
                    error: Some(e.to_string()),
                });
                break;
            }
        };
        observe(k, &*planner, &tether);
        let optimal_length = optimum
            .plan(&req, &StopCondition::time(cfg.step_timeout_s), &mut ChaCha8Rng::seed_from_u64(0))
            .ok()
            .map(|o| polyline_length(&o.path));
        let ends =
            path.first().is_some_and(|p| p.dist(position) < 1e-6) && path.last().is_some_and(|p| p.dist(goal) < 1e-6);
        let collision_free = scene.check_path(&path, radius, 1e-9).is_ok();
        let along = max_abs_winding_along(tether.winding(), &path, &centers);
        let longest = tether.max_taut_length_along(&path).ok();
        let executed = tether.extend(&path[1.min(path.len())..]);
        let (tangle_free, max_abs_winding) = (!tether.is_tangled(cfg.threshold), tether.max_abs_winding());
        let error = executed.as_ref().err().map(|e| format!("cannot execute the path: {e}"));
        let failed = error.is_some();
        steps.push(StepRecord {
            path: path.iter().map(|&p| xy(p)).collect(),
            time_s,
            reached: ends && !failed,
            collision_free,
            tangle_free,
            max_abs_winding,
            // Also below at the end: the taut tether's winding is the sum's, up to rounding.
            tangle_free_along: tangle_free && veto.allows(&[along]),
            max_abs_winding_along: Some(along),
            optimal_length,
            tether_length: tether.taut_length(),
            max_tether_length_along: longest,
            within_tether_length: cfg
                .tether_length
                .map(|_| longest.is_some_and(|l| within_tether_length(cfg.tether_length, l))),
            stats: Some(stats),
            error,
        });
        if failed {
            break;
        }
        position = goal;
    }
    let reach = steps.len() == waypoints.len() && steps.iter().all(|s| s.reached && s.collision_free);
    let tangle_free = reach && steps.iter().all(|s| s.tangle_free);
    let tangle_free_along = reach && steps.iter().all(|s| s.tangle_free_along);
    let within_length = cfg.tether_length.map(|_| reach && steps.iter().all(|s| s.within_tether_length == Some(true)));
    Ok(TrialRecord {
        trial: i,
        planner: kind,
        seed,
        scene: scene.to_json_value(),
        anchor: xy(anchor),
        waypoints: waypoints.iter().map(|&p| xy(p)).collect(),
        robot_radius: radius,
        steps,
        reach,
        tangle_free,
        tangle_free_along,
        topo_energy: cfg.barrier.energy(tether.winding()),
        within_tether_length: within_length,
    })
}

/// What [`replay_steps`] calls for each step.
pub type StepVisitor<'a> = dyn FnMut(usize, &StepRecord, &[Vec2], &TetherState, bool) -> Result<()> + 'a;

/// Replays a record step by step for what the tether did: `each(k, step, its path, the tether
/// after it, ok)`, where a step whose path cannot be executed leaves the tether as it was and
/// `ok` false (a step without a path moves nothing: `ok` true).
pub fn replay_steps(scene: &Scene, rec: &TrialRecord, each: &mut StepVisitor<'_>) -> Result<()> {
    let mut tether = TetherState::new(Arc::new(FreeSpace::new(scene)?), Vec2::new(rec.anchor[0], rec.anchor[1]))?;
    for (k, step) in rec.steps.iter().enumerate() {
        let path = points(&step.path);
        let ok = path.len() <= 1 || tether.extend(&path[1..]).is_ok();
        each(k, step, &path, &tether, ok)?;
    }
    Ok(())
}

/// The executed history of a record (up to a step that cannot be executed) and its taut tether.
pub fn replay(scene: &Scene, rec: &TrialRecord) -> Result<(Vec<Vec2>, Vec<Vec2>)> {
    let space = Arc::new(FreeSpace::new(scene)?);
    let mut tether = TetherState::new(space, Vec2::new(rec.anchor[0], rec.anchor[1]))?;
    for s in rec.steps.iter().filter(|s| s.path.len() > 1) {
        if tether.extend(&points(&s.path)[1..]).is_err() {
            break;
        }
    }
    Ok((tether.history().to_vec(), tether.taut()))
}
