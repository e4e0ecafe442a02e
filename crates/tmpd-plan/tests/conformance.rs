//! One conformance suite for every planner, on the same fixed-seed benchmark scenes: valid
//! requests give collision-free paths from the start to the goal, bad requests give typed errors,
//! the same seed gives the same path, and the topology-aware planners never tangle.
#![allow(clippy::unwrap_used)]

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;
use tmpd_geom::{SceneGenConfig, TrialConfig, Vec2, base_map, random_scene, sample_trial};
use tmpd_plan::{PlanError, PlanRequest, Planner, RrtConnect, StopCondition, TopoAstar, TopoRrt};
use tmpd_topo::{FreeSpace, TetherState};

fn planners() -> Vec<(Box<dyn Planner>, f64, bool)> {
    // (planner, robot radius it guarantees, tangle-aware)
    vec![
        (Box::new(RrtConnect::default()), 0.05, false),
        (Box::new(TopoRrt::default()), 0.05, true),
        (Box::new(TopoAstar::default()), 0.02, true),
    ]
}

#[test]
fn lifelong_trials_are_collision_free_and_reach_every_goal() {
    let base = base_map("dense2d").unwrap();
    for (mut planner, radius, aware) in planners() {
        for seed in 0..4u64 {
            let scene = random_scene(&base, &SceneGenConfig::default(), seed);
            let trial = sample_trial(&scene, &TrialConfig::default(), seed).unwrap();
            let space = Arc::new(FreeSpace::new(&scene).unwrap());
            let mut tether = TetherState::new(space, trial.anchor).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            for &goal in &trial.waypoints {
                let req =
                    PlanRequest { scene: &scene, robot_radius: 0.05, start: tether.end(), goal, tether: Some(&tether) };
                let out = planner.plan(&req, &StopCondition::time(30.0), &mut rng).unwrap();
                let p = &out.path;
                assert_eq!(p[0], req.start, "{}", planner.name());
                assert_eq!(*p.last().unwrap(), goal, "{}", planner.name());
                assert!(p.windows(2).all(|w| scene.segment_is_free(w[0], w[1], radius)), "{} collides", planner.name());
                tether.extend(p).unwrap();
                if aware {
                    assert!(
                        !tether.is_tangled(0.95),
                        "{} tangled the tether: {}",
                        planner.name(),
                        tether.max_abs_winding()
                    );
                }
            }
        }
    }
}

#[test]
fn the_same_seed_gives_the_same_path() {
    let scene = random_scene(&base_map("dense2d").unwrap(), &SceneGenConfig::default(), 2);
    let trial = sample_trial(&scene, &TrialConfig::default(), 2).unwrap();
    for (mut planner, _, _) in planners() {
        let req = PlanRequest {
            scene: &scene,
            robot_radius: 0.05,
            start: trial.anchor,
            goal: trial.waypoints[0],
            tether: None,
        };
        let a = planner.plan(&req, &StopCondition::time(30.0), &mut ChaCha8Rng::seed_from_u64(1)).unwrap().path;
        let b = planner.plan(&req, &StopCondition::time(30.0), &mut ChaCha8Rng::seed_from_u64(1)).unwrap().path;
        assert_eq!(a, b, "{}", planner.name());
    }
}

#[test]
fn bad_requests_are_typed_errors() {
    let scene = random_scene(&base_map("dense2d").unwrap(), &SceneGenConfig::default(), 0);
    let inside = scene.obstacles[0].shape.center();
    let trial = sample_trial(&scene, &TrialConfig::default(), 0).unwrap();
    for (mut planner, _, _) in planners() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let stop = StopCondition::time(5.0);
        let bad_start =
            PlanRequest { scene: &scene, robot_radius: 0.05, start: inside, goal: trial.anchor, tether: None };
        assert!(
            matches!(planner.plan(&bad_start, &stop, &mut rng), Err(PlanError::InvalidStart { .. })),
            "{}",
            planner.name()
        );
        let bad_goal = PlanRequest { goal: Vec2::new(5.0, 0.0), start: trial.anchor, ..bad_start };
        assert!(
            matches!(planner.plan(&bad_goal, &stop, &mut rng), Err(PlanError::InvalidGoal { .. })),
            "{}",
            planner.name()
        );
        let nan = PlanRequest { goal: Vec2::new(f64::NAN, 0.0), ..bad_goal };
        assert!(
            matches!(planner.plan(&nan, &stop, &mut rng), Err(PlanError::InvalidGoal { .. })),
            "{}",
            planner.name()
        );
    }
}

#[test]
fn an_unreachable_goal_ends_in_a_typed_error() {
    // A goal walled in by four boxes.
    let mut scene = random_scene(&base_map("dense2d").unwrap(), &SceneGenConfig::default(), 0);
    scene.obstacles.clear();
    let g = Vec2::new(0.5, 0.5);
    for (dx, dy, hx, hy) in
        [(0.2, 0.0, 0.02, 0.22), (-0.2, 0.0, 0.02, 0.22), (0.0, 0.2, 0.22, 0.02), (0.0, -0.2, 0.22, 0.02)]
    {
        scene.obstacles.push(tmpd_geom::Obstacle::rect(g + Vec2::new(dx, dy), Vec2::new(hx, hy)));
    }
    for (mut planner, _, _) in planners() {
        let req =
            PlanRequest { scene: &scene, robot_radius: 0.05, start: Vec2::new(-0.5, -0.5), goal: g, tether: None };
        let stop = StopCondition { max_time: Some(std::time::Duration::from_secs(20)), max_iterations: Some(20_000) };
        let e = planner.plan(&req, &stop, &mut ChaCha8Rng::seed_from_u64(0)).unwrap_err();
        assert!(
            matches!(
                e,
                PlanError::Timeout { .. } | PlanError::SearchExhausted { .. } | PlanError::TreesExhausted { .. }
            ),
            "{}: {e}",
            planner.name()
        );
    }
}

#[test]
fn topo_planners_avoid_the_tangle_that_the_shortest_path_makes() {
    // History: a loop 0.8 times around one circle; the goal lies on the far side, so the short way
    // continues the wrap past 1 turn while a tangle-free path must go back around.
    let scene = tmpd_geom::Scene::new(
        tmpd_geom::Bounds::square(1.0),
        vec![tmpd_geom::Obstacle::circle(Vec2::new(0.0, 0.0), 0.2)],
    );
    let space = Arc::new(FreeSpace::new(&scene).unwrap());
    let hist: Vec<Vec2> = (0..=80)
        .map(|i| std::f64::consts::TAU * 0.8 * i as f64 / 80.0)
        .map(|t| Vec2::new(t.cos(), t.sin()) * 0.5)
        .collect();
    let tether = TetherState::from_path(space, &hist).unwrap();
    let goal = Vec2::new(0.5, 0.05);
    for (mut planner, _, aware) in planners() {
        if !aware {
            continue;
        }
        let req = PlanRequest { scene: &scene, robot_radius: 0.05, start: tether.end(), goal, tether: Some(&tether) };
        let out = planner.plan(&req, &StopCondition::time(30.0), &mut ChaCha8Rng::seed_from_u64(3)).unwrap();
        let mut after = tether.clone();
        after.extend(&out.path).unwrap();
        assert!(after.max_abs_winding() < 0.95, "{}: {}", planner.name(), after.max_abs_winding());
    }
}
