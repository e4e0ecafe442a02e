//! `tmpd plan`: one planning query with any planner.

use anyhow::{Context, Result, bail};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use std::path::PathBuf;
use std::sync::Arc;
use tmpd_diffusion::{PlannerKind, Prior};
use tmpd_geom::Vec2;
use tmpd_io::{read_path, read_scene};
use tmpd_plan::{PlanRequest, StopCondition, TopoVg, TopoVgConfig, judge};
use tmpd_topo::{DEFAULT_THRESHOLD, FreeSpace, PATH_TOLERANCE, TetherState};

/// Topo-A*'s closed-set key on the command line.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum KeyName {
    /// The exact reduced sleeve.
    Exact,
    /// The paper's winding vector quantised to 0.1.
    Winding,
}

/// The settings the command line gives `planner` (the Topo-A* flags), with `--config` merged
/// over them, then `--veto` and `--tether-length` (where the planner has them) and `--candidates`.
fn overrides(a: &Args) -> Result<Value> {
    let mut v = json!({});
    if a.planner == PlannerKind::TopoAstar {
        let key = match a.astar_key {
            KeyName::Exact => json!({"kind": "exact"}),
            KeyName::Winding => json!({"kind": "winding", "tolerance": 0.1}),
        };
        v = json!({"resolution": a.astar_resolution, "key": key});
    }
    if let Some(text) = &a.config {
        let extra: Value = serde_json::from_str(text).context("--config is not valid JSON")?;
        let Value::Object(extra) = extra else { bail!("--config must be a JSON object") };
        for (k, x) in extra {
            v[k] = x;
        }
    }
    let (mode, kind, capstan) = a.vetoes.parse()?;
    if let Some(mode) = mode {
        a.planner.add_veto_mode(&mut v, mode);
    }
    if let Some(kind) = kind {
        a.planner.add_veto_kind(&mut v, kind, capstan);
    }
    if a.tether_length.is_some() {
        a.planner.add_tether_length(&mut v, a.tether_length);
    }
    if let Some(c) = a.candidates {
        v["candidates"] = json!(c);
    }
    Ok(v)
}

/// Parses `x,y`.
pub fn parse_point(s: &str) -> Result<Vec2, String> {
    let parts: Vec<&str> = s.split(',').collect();
    let nums: Vec<f64> = parts.iter().filter_map(|p| p.trim().parse().ok()).collect();
    match nums.as_slice() {
        [x, y] if parts.len() == 2 && x.is_finite() && y.is_finite() => Ok(Vec2::new(*x, *y)),
        _ => Err(format!("expected two finite numbers as x,y, got '{s}'")),
    }
}

/// Arguments of `tmpd plan`.
#[derive(clap::Args)]
pub struct Args {
    /// Which planner: rrt-connect, topo-rrt, topo-astar, topo-vg, mpd, tmpd, or mpd-paper /
    /// tmpd-paper (the paper's protocol: one batch, no repair, no retries).
    #[arg(long)]
    planner: PlannerKind,
    /// Scene JSON file.
    #[arg(long)]
    scene: PathBuf,
    /// Start `x,y` (the robot's position: the end of the tether, if one is given).
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    start: Vec2,
    /// Goal `x,y`.
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    goal: Vec2,
    /// Executed history from the anchor to the start (Path JSON); without it the anchor is the start.
    #[arg(long)]
    tether: Option<PathBuf>,
    /// Robot radius: every planner plans at it (the benchmark's relaxed 0.02 for Topo-A* is a
    /// `tmpd bench` setting).
    #[arg(long, default_value_t = 0.05)]
    robot_radius: f64,
    /// Seed of the planner's randomness.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Time limit in seconds.
    #[arg(long, default_value_t = 30.0)]
    timeout: f64,
    /// Topo-A* lattice spacing (the paper: 0.01; its code: 0.005).
    #[arg(long, default_value_t = 0.01)]
    astar_resolution: f64,
    /// Topo-A* homotopy key.
    #[arg(long, value_enum, default_value = "exact")]
    astar_key: KeyName,
    /// Diffusion model (`model.safetensors` with its `model.json` beside it) for mpd and tmpd;
    /// default: the shipped model.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Run mpd's and tmpd's network on the fast convolutions (Winograd + direct SIMD kernels):
    /// faster, its plans differ from the default's at the float level.
    #[arg(long)]
    fast_kernels: bool,
    #[command(flatten)]
    vetoes: super::VetoArgs,
    /// The planner's settings as a JSON object merged over its defaults, e.g.
    /// `{"sampler": {"samples": 100}}` for tmpd (field names as in config.json's `settings`).
    #[arg(long)]
    config: Option<String>,
    /// Tether length budget: the taut tether of history ∪ every prefix of the path is never
    /// longer than this (topo-vg: the shortest path under it; topo-astar, topo-rrt and tmpd veto
    /// paths over it). MPD and RRTConnect have no tether model and refuse it.
    #[arg(long)]
    tether_length: Option<f64>,
    /// tmpd only: where the back-end's candidates come from, `diffusion` (the paper's, default) or
    /// `diffusion+topo-vg` (also Topo-VG's best classes).
    #[arg(long)]
    candidates: Option<tmpd_diffusion::Candidates>,
    /// topo-vg only: also print the K shortest tangle-free paths in distinct classes, shortest
    /// first (`"classes"`; fewer when fewer exist).
    #[arg(long)]
    classes: Option<usize>,
}

/// Runs `tmpd plan`.
pub fn run(a: Args) -> Result<()> {
    if !(a.robot_radius >= 0.0 && a.robot_radius.is_finite()) {
        bail!("--robot-radius must be a finite non-negative number");
    }
    if !(a.astar_resolution > 0.0 && a.astar_resolution.is_finite()) {
        bail!("--astar-resolution must be a positive number");
    }
    if !(a.timeout > 0.0 && a.timeout.is_finite()) {
        bail!("--timeout must be a positive number of seconds");
    }
    if a.classes.is_some() && a.planner != PlannerKind::TopoVg {
        bail!("--classes needs --planner topo-vg");
    }
    if a.candidates.is_some() && a.planner != PlannerKind::Tmpd {
        bail!("--candidates needs --planner tmpd");
    }
    if a.tether_length.is_some() && !a.planner.is_tether_aware() {
        bail!("--tether-length needs a tethered planner (topo-vg, topo-astar, topo-rrt or tmpd)");
    }
    if a.tether_length.is_some_and(|l| !(l > 0.0 && l.is_finite())) {
        bail!("--tether-length must be a positive number");
    }
    let (_, kind, capstan) = a.vetoes.parse()?;
    let capstan_veto = kind.is_some_and(|k| k != tmpd_diffusion::VetoKind::Winding);
    if capstan_veto && !a.planner.is_tether_aware() {
        bail!("--veto capstan|both needs a tethered planner (topo-vg, topo-astar, topo-rrt or tmpd)");
    }
    if a.vetoes.max_tension_ratio.is_some() && !capstan_veto {
        bail!("--max-tension-ratio needs --veto capstan or --veto both");
    }
    if a.classes == Some(0) {
        bail!("--classes must be at least 1");
    }
    let scene = read_scene(&a.scene)?;
    PlanRequest { scene: &scene, robot_radius: a.robot_radius, start: a.start, goal: a.goal, tether: None }
        .validate()?;
    let space = Arc::new(FreeSpace::new(&scene).with_context(|| format!("scene file {}", a.scene.display()))?);
    let tether = match &a.tether {
        Some(file) => {
            let hist = read_path(file)?;
            scene.check_path(&hist, 0.0, PATH_TOLERANCE).with_context(|| format!("tether file {}", file.display()))?;
            if hist.last().is_some_and(|e| e.dist(a.start) > 1e-9) {
                bail!("tether file {} ends at {:?}, not at the start {:?}", file.display(), hist.last(), a.start);
            }
            TetherState::from_path(space.clone(), &hist).with_context(|| format!("tether file {}", file.display()))?
        }
        None => TetherState::new(space.clone(), a.start).context("the start")?,
    };
    let model = if a.planner.uses_model() {
        Some(crate::model::load(a.model.as_deref(), a.fast_kernels)? as Arc<dyn Prior>)
    } else {
        None
    };
    let mut planner = a.planner.build(model, &overrides(&a)?)?;
    // The output reports the capstan ratio at the planner's capstan veto, else at --mu.
    let settings = planner.settings();
    let vetoed = a.planner.tether_setting(&settings, "capstan").and_then(|v| serde_json::from_value(v.clone()).ok());
    let report_capstan = vetoed.or(a.vetoes.mu.is_some().then_some(capstan));
    let req = PlanRequest {
        scene: &scene,
        robot_radius: a.robot_radius,
        start: a.start,
        goal: a.goal,
        tether: Some(&tether),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(a.seed);
    let out = planner
        .plan(&req, &StopCondition::time(a.timeout), &mut rng)
        .with_context(|| format!("{} found no path", planner.name()))?;
    let report = judge(planner.name(), &tether, out, DEFAULT_THRESHOLD, a.tether_length, report_capstan)
        .context("the planned path")?;
    let classes = match a.classes {
        Some(k) => {
            let cfg: TopoVgConfig = serde_json::from_value(planner.settings()).context("topo-vg's settings")?;
            let found = TopoVg::new(cfg)
                .plan_classes(&req, &StopCondition::time(a.timeout), k)
                .context("topo-vg found no class")?;
            let paths: Vec<Vec<[f64; 2]>> = found.iter().map(|o| o.path.iter().map(|p| [p.x, p.y]).collect()).collect();
            Some(paths)
        }
        None => None,
    };
    let mut result = serde_json::to_value(&report)?;
    if let Some(paths) = classes {
        result["classes"] = json!(paths);
    }
    println!("{result}");
    Ok(())
}
