//! One conformance suite for every planner of the registry, on the same fixed-seed random
//! benchmark scenes and trials (`random_scene` + `sample_trial`, seeds 0–2): a found path runs
//! from the start to the goal and is collision-free at the requested radius (exact segment tests);
//! a planner's tangle verdict equals the taut tether's; Topo-A*, Topo-RRT and Topo-VG never tangle
//! (TMPD may return its flagged fallback; the paper-protocol rows, one batch with no repair, may
//! also end a query with no free sample, a typed error); bad requests and bad settings give typed errors; stop
//! conditions (time and iterations) end the call; the same seed gives the same path.
//!
//! MPD and TMPD run on a [`ScriptedPrior`]: for a registered start/goal pair it predicts the noise
//! that makes x̂₀ a known collision-free route, so the samples are that route (plus guidance); for
//! any other pair, the straight line. No trained model is involved: the suite
//! checks the planners' contract, not the model's quality.
#![allow(clippy::unwrap_used, missing_docs)]

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;
use tmpd_diffusion::{PlannerKind, Prior, ScriptedPrior};
use tmpd_geom::{Bounds, Obstacle, Scene, SceneGenConfig, TrialConfig, Vec2, base_map, random_scene, sample_trial};
use tmpd_plan::{PlanError, PlanRequest, Planner, RrtConnect, RrtConnectConfig, StopCondition};
use tmpd_topo::{FreeSpace, TetherState};

const H: usize = 48;

const RADIUS: f64 = 0.05;
const SEEDS: std::ops::Range<u64> = 0..3;

/// A collision-free route from `a` to `b` as exactly `H` points: an RRTConnect path, shortcut
/// with a margin where the margin allows (so that guidance can move it a little), every vertex
/// kept and the rest of the points spread along its segments, so the polyline through the `H`
/// points is the route itself.
fn route(scene: &Scene, a: Vec2, b: Vec2) -> Vec<Vec2> {
    let mut rrt = RrtConnect { cfg: RrtConnectConfig::default() };
    let req = PlanRequest { scene, robot_radius: RADIUS, start: a, goal: b, tether: None };
    let path = rrt.plan(&req, &StopCondition::time(30.0), &mut ChaCha8Rng::seed_from_u64(7)).unwrap().path;
    let mut corners = vec![path[0]];
    let mut i = 0;
    while i + 1 < path.len() {
        let sight = |r: f64| (i + 1..path.len()).rev().find(|&j| scene.segment_is_free(path[i], path[j], r));
        let j = sight(RADIUS + 0.02).or_else(|| sight(RADIUS)).unwrap_or(i + 1);
        corners.push(path[j]);
        i = j;
    }
    assert!(corners.len() <= H, "a route of {} corners", corners.len());
    let total = tmpd_geom::polyline_length(&corners);
    let mut out = vec![corners[0]];
    let spare = H - corners.len();
    let mut given = 0;
    for (k, w) in corners.windows(2).enumerate() {
        // Interior points of this segment, by its share of the length (the last takes the rest).
        let n =
            if k + 2 == corners.len() { spare - given } else { ((w[0].dist(w[1]) / total) * spare as f64) as usize };
        given += n;
        for m in 1..=n {
            out.push(w[0].lerp(w[1], m as f64 / (n + 1) as f64));
        }
        out.push(w[1]);
    }
    out
}

/// The benchmark trials of the suite, with a route for each step.
fn trials() -> Vec<(Scene, Vec2, Vec<Vec2>)> {
    let base = base_map("dense2d").unwrap();
    SEEDS
        .map(|seed| {
            let scene = random_scene(&base, &SceneGenConfig::default(), seed);
            let trial = sample_trial(&scene, &TrialConfig::default(), seed).unwrap();
            (scene, trial.anchor, trial.waypoints)
        })
        .collect()
}

fn prior() -> Arc<ScriptedPrior> {
    let mut prior = ScriptedPrior::straight(H);
    for (scene, anchor, goals) in trials() {
        let mut at = anchor;
        for g in goals {
            prior = prior.with_route(&route(&scene, at, g));
            at = g;
        }
    }
    Arc::new(prior)
}

/// Every planner of the registry, built with its defaults (the diffusion ones on `prior`).
fn planners(prior: &Arc<ScriptedPrior>) -> Vec<(PlannerKind, Box<dyn Planner + Send>)> {
    let model: Arc<dyn Prior> = prior.clone();
    PlannerKind::ALL.iter().map(|&k| (k, k.build(Some(model.clone()), &serde_json::Value::Null).unwrap())).collect()
}

/// Asserts the contract of one successful call.
fn check_outcome(k: PlannerKind, req: &PlanRequest, out: &tmpd_plan::PlanOutcome, after: &TetherState) {
    let p = &out.path;
    assert_eq!(p.first(), Some(&req.start), "{k}: starts at the start");
    assert_eq!(p.last(), Some(&req.goal), "{k}: ends at the goal");
    for (i, w) in p.windows(2).enumerate() {
        assert!(req.scene.segment_is_free(w[0], w[1], req.robot_radius), "{k}: segment {i} collides");
    }
    let verdict = !after.is_tangled(0.95);
    if let Some(claim) = out.tangle_free {
        assert_eq!(claim, verdict, "{k}: its tangle verdict is the taut tether's ({})", after.max_abs_winding());
    }
    if k.is_tether_aware() {
        assert!(out.tangle_free.is_some(), "{k}: a tether-aware planner states its verdict");
    }
    if matches!(k, PlannerKind::TopoAstar | PlannerKind::TopoRrt | PlannerKind::TopoVg) {
        assert!(verdict, "{k} tangled the tether: {}", after.max_abs_winding());
    }
}

#[test]
fn every_planner_meets_the_contract_on_the_same_lifelong_trials() {
    let prior = prior();
    for (k, mut planner) in planners(&prior) {
        for (t, (scene, anchor, goals)) in trials().into_iter().enumerate() {
            let space = Arc::new(FreeSpace::new(&scene).unwrap());
            let mut tether = TetherState::new(space, anchor).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(t as u64);
            for &goal in &goals {
                let req = PlanRequest {
                    scene: &scene,
                    robot_radius: RADIUS,
                    start: tether.end(),
                    goal,
                    tether: Some(&tether),
                };
                let out = match planner.plan(&req, &StopCondition::time(30.0), &mut rng) {
                    Err(PlanError::NoFreeSample { batches: 1, .. }) if k.is_paper_protocol() => break,
                    out => out.unwrap_or_else(|e| panic!("{k}, trial {t}: {e}")),
                };
                let mut after = tether.clone();
                after.extend(&out.path).unwrap();
                check_outcome(k, &req, &out, &after);
                tether = after;
            }
        }
    }
}

#[test]
fn the_same_seed_gives_the_same_path() {
    let prior = prior();
    let (scene, anchor, goals) = trials().remove(1);
    for (k, mut planner) in planners(&prior) {
        let req = PlanRequest { scene: &scene, robot_radius: RADIUS, start: anchor, goal: goals[0], tether: None };
        let mut run =
            || planner.plan(&req, &StopCondition::time(30.0), &mut ChaCha8Rng::seed_from_u64(1)).unwrap().path;
        let (a, b) = (run(), run());
        assert_eq!(a, b, "{k}");
    }
}

/// Whether an error is the one a case expects.
type Expected = fn(&PlanError) -> bool;

#[test]
fn bad_requests_are_typed_errors() {
    let prior = prior();
    let (scene, anchor, goals) = trials().remove(0);
    let inside = scene.obstacles[0].shape.center();
    let other = TetherState::new(Arc::new(FreeSpace::new(&scene).unwrap()), goals[0]).unwrap();
    for (k, mut planner) in planners(&prior) {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let stop = StopCondition::time(5.0);
        let ok = PlanRequest { scene: &scene, robot_radius: RADIUS, start: anchor, goal: goals[0], tether: None };
        let cases: [(PlanRequest, Expected); 6] = [
            (PlanRequest { start: inside, ..ok }, |e| matches!(e, PlanError::InvalidStart { .. })),
            (PlanRequest { start: Vec2::new(f64::NAN, 0.0), ..ok }, |e| matches!(e, PlanError::InvalidStart { .. })),
            (PlanRequest { goal: Vec2::new(5.0, 0.0), ..ok }, |e| matches!(e, PlanError::InvalidGoal { .. })),
            (PlanRequest { goal: Vec2::new(0.0, f64::INFINITY), ..ok }, |e| matches!(e, PlanError::InvalidGoal { .. })),
            (PlanRequest { robot_radius: f64::NAN, ..ok }, |e| matches!(e, PlanError::InvalidRadius { .. })),
            (PlanRequest { tether: Some(&other), ..ok }, |e| matches!(e, PlanError::TetherNotAtStart { .. })),
        ];
        for (i, (req, expected)) in cases.iter().enumerate() {
            match planner.plan(req, &stop, &mut rng) {
                Err(e) => assert!(expected(&e), "{k}, case {i}: {e}"),
                Ok(_) => panic!("{k}, case {i}: planned a bad request"),
            }
        }
    }
}

/// A goal walled in by four boxes: no planner can reach it.
fn walled_goal() -> (Scene, Vec2, Vec2) {
    let g = Vec2::new(0.5, 0.5);
    let walls = [(0.2, 0.0, 0.02, 0.22), (-0.2, 0.0, 0.02, 0.22), (0.0, 0.2, 0.22, 0.02), (0.0, -0.2, 0.22, 0.02)];
    let obstacles = walls.iter().map(|&(dx, dy, hx, hy)| Obstacle::rect(g + Vec2::new(dx, dy), Vec2::new(hx, hy)));
    (Scene::new(Bounds::square(1.0), obstacles.collect()), Vec2::new(-0.5, -0.5), g)
}

#[test]
fn an_unreachable_goal_ends_in_a_typed_error() {
    let prior = prior();
    let (scene, start, goal) = walled_goal();
    for (k, mut planner) in planners(&prior) {
        let req = PlanRequest { scene: &scene, robot_radius: RADIUS, start, goal, tether: None };
        let stop = StopCondition { max_time: Some(std::time::Duration::from_secs(20)), max_iterations: Some(20_000) };
        let e = planner.plan(&req, &stop, &mut ChaCha8Rng::seed_from_u64(0)).unwrap_err();
        let typed = matches!(
            e,
            PlanError::Timeout { .. }
                | PlanError::SearchExhausted { .. }
                | PlanError::TreesExhausted { .. }
                | PlanError::NoFreeSample { .. }
        );
        assert!(typed, "{k}: {e}");
    }
}

#[test]
fn every_planner_honours_its_iteration_budget_and_its_time_limit() {
    let prior = prior();
    let (scene, start, goal) = walled_goal();
    let req = PlanRequest { scene: &scene, robot_radius: RADIUS, start, goal, tether: None };
    for (k, mut planner) in planners(&prior) {
        // An iteration budget: the planner's own unit (samples, expansions, batches).
        let budget = if k.uses_model() { 2 } else { 500 };
        let e = planner.plan(&req, &StopCondition::iterations(budget), &mut ChaCha8Rng::seed_from_u64(0)).unwrap_err();
        match e {
            PlanError::Timeout { iterations, .. } => assert!(iterations <= budget, "{k}: {iterations} > {budget}"),
            // A paper-protocol row has no retries: its one batch is all it draws.
            PlanError::NoFreeSample { batches: 1, .. } if k.is_paper_protocol() => {}
            // Topo-A* may exhaust the walled-off lattice first.
            PlanError::SearchExhausted { expanded, .. } => assert!(expanded <= budget, "{k}: {expanded}"),
            e => panic!("{k}: {e}"),
        }
        // A time limit that is already over: the planner returns after its first check (search
        // planners read the clock every 64 iterations, diffusion planners after each batch).
        let over = StopCondition::time(0.0);
        match planner.plan(&req, &over, &mut ChaCha8Rng::seed_from_u64(0)).unwrap_err() {
            PlanError::Timeout { iterations, .. } => {
                assert!(iterations <= if k.uses_model() { 1 } else { 64 }, "{k}: {iterations}")
            }
            PlanError::NoFreeSample { batches: 1, .. } if k.is_paper_protocol() => {}
            e => panic!("{k}: {e}"),
        }
    }
}

#[test]
fn topo_planners_avoid_the_tangle_that_the_shortest_path_makes() {
    // History: a loop 0.8 times around one circle; the goal lies on the far side, so the short way
    // continues the wrap past 1 turn while a tangle-free path must go back around.
    let scene = Scene::new(Bounds::square(1.0), vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.2)]);
    let space = Arc::new(FreeSpace::new(&scene).unwrap());
    let hist: Vec<Vec2> = (0..=80)
        .map(|i| std::f64::consts::TAU * 0.8 * i as f64 / 80.0)
        .map(|t| Vec2::new(t.cos(), t.sin()) * 0.5)
        .collect();
    let tether = TetherState::from_path(space, &hist).unwrap();
    let goal = Vec2::new(0.5, 0.05);
    for (k, mut planner) in planners(&prior()) {
        if !k.is_tether_aware() {
            continue;
        }
        let req = PlanRequest { scene: &scene, robot_radius: RADIUS, start: tether.end(), goal, tether: Some(&tether) };
        let out = planner.plan(&req, &StopCondition::time(30.0), &mut ChaCha8Rng::seed_from_u64(3)).unwrap();
        let mut after = tether.clone();
        after.extend(&out.path).unwrap();
        check_outcome(k, &req, &out, &after);
        // A paper-protocol row has no retries: its flagged fallback is an honest answer.
        if !k.is_paper_protocol() {
            assert!(after.max_abs_winding() < 0.95, "{k}: {}", after.max_abs_winding());
        }
    }
}

#[test]
fn an_explicit_robot_radius_wins_for_every_planner() {
    // Regression (issue 15): Topo-A* replaced an explicit radius with the paper's relaxed 0.02 and
    // returned paths 0.041-0.047 from obstacles at a requested 0.05.
    let prior = prior();
    let (scene, anchor, goals) = trials().remove(2);
    for r in [0.05, 0.06] {
        for (k, mut planner) in planners(&prior) {
            if k.uses_model() {
                continue; // the scripted routes are drawn for 0.05 only
            }
            let req = PlanRequest { scene: &scene, robot_radius: r, start: anchor, goal: goals[0], tether: None };
            let out = planner.plan(&req, &StopCondition::time(30.0), &mut ChaCha8Rng::seed_from_u64(0));
            let out = out.unwrap_or_else(|e| panic!("{k} at radius {r}: {e}"));
            let clearance =
                out.path.windows(2).map(|w| scene.segment_sdf(w[0], w[1], 0.0).0).fold(f64::INFINITY, f64::min);
            assert!(clearance >= r - 1e-9, "{k} at radius {r}: clearance {clearance}");
        }
    }
}

#[test]
fn settings_a_planner_cannot_plan_with_are_typed_errors() {
    let prior: Arc<dyn Prior> = prior();
    let (scene, anchor, goals) = trials().remove(0);
    let req = PlanRequest { scene: &scene, robot_radius: RADIUS, start: anchor, goal: goals[0], tether: None };
    let cases = [
        (PlannerKind::TopoRrt, serde_json::json!({"goal_bias": 2.0}), "goal_bias"),
        (PlannerKind::TopoRrt, serde_json::json!({"step": 0.0}), "step"),
        (PlannerKind::TopoAstar, serde_json::json!({"resolution": -0.01}), "resolution"),
        (PlannerKind::TopoAstar, serde_json::json!({"key": {"kind": "winding", "tolerance": 0.0}}), "key.tolerance"),
        (PlannerKind::RrtConnect, serde_json::json!({"max_extension": 0.0}), "max_extension"),
        (PlannerKind::Tmpd, serde_json::json!({"backend": {"threshold": -1.0}}), "backend.threshold"),
    ];
    for (k, settings, name) in cases {
        let mut planner = k.build(Some(prior.clone()), &settings).unwrap();
        match planner.plan(&req, &StopCondition::time(5.0), &mut ChaCha8Rng::seed_from_u64(0)) {
            Err(PlanError::InvalidSetting { field, .. }) => assert_eq!(field, name, "{k}"),
            other => panic!("{k} with {settings}: {:?}", other.map(|o| o.path.len())),
        }
    }
}

#[test]
fn every_tethered_planner_keeps_within_a_tether_length_budget() {
    // A tether wrapped half round a post over the top; the short way on to the goal, under the
    // post, would pull it out to ~2.4. Under a budget of 2.0 every tethered planner must come back
    // over the top (TMPD with Topo-VG's classes among its candidates: the scripted prior's straight
    // samples all collide here).
    let scene = Scene::new(Bounds::square(1.0), vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.3)]);
    let space = Arc::new(FreeSpace::new(&scene).unwrap());
    let hist: Vec<Vec2> = (0..=40)
        .map(|i| std::f64::consts::PI * (1.0 - i as f64 / 40.0))
        .map(|t| Vec2::new(t.cos(), t.sin()) * 0.8)
        .collect();
    let tether = TetherState::from_path(space, &hist).unwrap();
    let goal = Vec2::new(-0.6, -0.4);
    let req = PlanRequest { scene: &scene, robot_radius: RADIUS, start: tether.end(), goal, tether: Some(&tether) };
    let model: Arc<dyn Prior> = prior();
    for k in PlannerKind::ALL.into_iter().filter(|k| k.is_tether_aware()) {
        for budget in [None, Some(2.0), Some(1.0)] {
            let mut overrides = serde_json::json!({});
            if k.is_tmpd() {
                overrides["candidates"] = serde_json::json!("diffusion+topo-vg");
            }
            k.add_tether_length(&mut overrides, budget);
            let mut planner = k.build(Some(model.clone()), &overrides).unwrap();
            let out = planner.plan(&req, &StopCondition::time(30.0), &mut ChaCha8Rng::seed_from_u64(1));
            match budget {
                Some(limit) if limit < tether.taut_length() => match out {
                    Err(PlanError::TetherTooLong { .. }) => {}
                    other => panic!("{k}: a budget below the tether's length: {:?}", other.map(|o| o.path.len())),
                },
                _ => {
                    let out = out.unwrap_or_else(|e| panic!("{k} under {budget:?}: {e}"));
                    let mut after = tether.clone();
                    after.extend(&out.path).unwrap();
                    check_outcome(k, &req, &out, &after);
                    let longest = tether.max_taut_length_along(&out.path).unwrap();
                    if let Some(limit) = budget {
                        assert!(longest <= limit * (1.0 + 1e-9), "{k}: the tether reached {longest} > {limit}");
                        assert!(after.taut_length() < 1.0, "{k}: came back over the top");
                    }
                }
            }
        }
    }
}
