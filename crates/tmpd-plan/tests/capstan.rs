//! The capstan (snag) veto in the topology planners (issue 20): a tether that wraps an obstacle
//! by a large angle is refused even though it winds it by less than the threshold.
#![allow(clippy::unwrap_used, missing_docs)]

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;
use tmpd_geom::{Bounds, Obstacle, Scene, Vec2};
use tmpd_plan::{
    CapstanVeto, PlanError, PlanRequest, Planner, StopCondition, TopoAstar, TopoAstarConfig, TopoRrt, TopoRrtConfig,
    TopoVg, TopoVgConfig,
};
use tmpd_topo::{FreeSpace, TetherState};

/// One post at the origin; the tether went from the anchor on its left over the top and round
/// its right side to below it. The goal is below-left: the short way on along the bottom leaves
/// the tether wrapping the post by about 175° (e^{0.3θ} ≈ 2.5) at 0.86 turn of winding, under the
/// threshold; going back over the top unwraps it.
fn setup() -> (Scene, TetherState, Vec2) {
    let scene = Scene::new(Bounds::square(1.0), vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.2)]);
    let space = Arc::new(FreeSpace::new(&scene).unwrap());
    let p = |x: f64, y: f64| Vec2::new(x, y);
    let history = [p(-0.6, 0.0), p(-0.3, 0.35), p(0.3, 0.35), p(0.5, 0.0), p(0.3, -0.35)];
    (scene, TetherState::from_path(space, &history).unwrap(), p(-0.3, -0.35))
}

const MU: f64 = 0.3;
const K: f64 = 2.0;

/// The capstan ratio of tether ∪ path at every vertex of the path, and after it.
fn ratios(tether: &TetherState, path: &[Vec2]) -> (f64, f64, f64) {
    let mut t = tether.clone();
    let mut max = t.capstan_ratio(MU);
    for &q in &path[1..] {
        t.extend(&[q]).unwrap();
        max = max.max(t.capstan_ratio(MU));
    }
    (t.capstan_ratio(MU), max, t.max_abs_winding())
}

fn plan(p: &mut dyn Planner, scene: &Scene, tether: &TetherState, goal: Vec2) -> Result<Vec<Vec2>, PlanError> {
    let req = PlanRequest { scene, robot_radius: 0.05, start: tether.end(), goal, tether: Some(tether) };
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    Ok(p.plan(&req, &StopCondition::time(60.0), &mut rng)?.path)
}

#[test]
fn the_topology_planners_keep_the_tether_sliding_under_the_capstan_veto() {
    let (scene, tether, goal) = setup();
    let veto = Some(CapstanVeto { mu: MU, max_ratio: K });
    // Without it, the shortest tangle-free path snags: the short way along the bottom.
    let short = plan(&mut TopoVg::new(TopoVgConfig::default()), &scene, &tether, goal).unwrap();
    let (after, _, w) = ratios(&tether, &short);
    assert!(after > K && w < 0.95, "the short way passes the winding veto but holds {after}");
    let planners: Vec<(&str, Box<dyn Planner>)> = vec![
        ("topo-vg", Box::new(TopoVg::new(TopoVgConfig { capstan: veto, ..Default::default() }))),
        (
            "topo-astar",
            Box::new(TopoAstar::new(TopoAstarConfig { capstan: veto, resolution: 0.02, ..Default::default() })),
        ),
        ("topo-rrt", Box::new(TopoRrt::new(TopoRrtConfig { capstan: veto, ..Default::default() }))),
    ];
    for (name, mut p) in planners {
        let path = plan(p.as_mut(), &scene, &tether, goal).unwrap();
        assert!(path.last().unwrap().dist(goal) < 1e-9, "{name} reaches the goal");
        let (after, max, w) = ratios(&tether, &path);
        assert!(max < K && after < K && w < 0.95, "{name}: {after} at the end, {max} along, |W| {w}");
    }
    // Bad settings are typed errors naming the field.
    let bad = Some(CapstanVeto { mu: -0.1, max_ratio: K });
    match plan(&mut TopoVg::new(TopoVgConfig { capstan: bad, ..Default::default() }), &scene, &tether, goal) {
        Err(PlanError::InvalidSetting { field, .. }) => assert_eq!(field, "capstan.mu"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn topo_astar_gives_up_on_a_goal_every_path_to_which_snags() {
    // A post between start and goal, and a veto no wrap passes (e^{0.3θ} < 1.001: θ < 0.2°):
    // every state whose tether touches the post snags; the search must end exhausted, with no
    // path and no timeout, having expanded only states that see the start past the post (each
    // state's tether is checked as it is expanded: 2541 expansions when only the paths found at
    // the goal were).
    let scene = Scene::new(Bounds::square(1.0), vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.2)]);
    let start = Vec2::new(-0.5, 0.0);
    let req = PlanRequest { scene: &scene, robot_radius: 0.05, start, goal: Vec2::new(0.5, 0.0), tether: None };
    let veto = Some(CapstanVeto { mu: MU, max_ratio: 1.001 });
    let mut p = TopoAstar::new(TopoAstarConfig { capstan: veto, resolution: 0.05, ..Default::default() });
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    match p.plan(&req, &StopCondition::time(120.0), &mut rng) {
        Err(PlanError::SearchExhausted { expanded, .. }) => {
            // Lattice points clear for the robot whose straight tether to the start misses the
            // post (shrunk by 0.01 for the polygons the tether is drawn round).
            let clear = |x: Vec2| {
                let t = ((x - start).dot(-start) / (x - start).dot(x - start)).clamp(0.0, 1.0);
                (start + (x - start) * t).norm() >= 0.19
            };
            let seen = (-20..40)
                .flat_map(|i| (-30..30).map(move |j| start + Vec2::new(i as f64, j as f64) * 0.05))
                .filter(|&x| scene.point_is_free(x, 0.05) && clear(x))
                .count();
            assert!(expanded <= seen, "{expanded} expansions, {seen} states see the start");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn topo_rrt_unwinds_through_a_corridor_that_the_snagging_class_reached_first() {
    // A benchmark step (fixture): the tether runs from the anchor along a corridor and round a
    // post, and the goal lies back along the corridor. The tree reaches the corridor first
    // straight from the start, a class that snags (e^{0.3θ} ≥ 5) partway along it; only the class
    // that first goes back round the post gets through. Before a refused extension was retried
    // from another class, 21 trees of 50 000 iterations failed here for every seed tried.
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/snag_corridor.json")).unwrap();
    let case: serde_json::Value = serde_json::from_str(&text).unwrap();
    let scene = Scene::from_json_str(&case["scene"].to_string()).unwrap();
    let point = |v: &serde_json::Value| Vec2::new(v[0].as_f64().unwrap(), v[1].as_f64().unwrap());
    let history: Vec<Vec2> = case["history"].as_array().unwrap().iter().map(point).collect();
    let goal = point(&case["goal"]);
    let tether = TetherState::from_path(Arc::new(FreeSpace::new(&scene).unwrap()), &history).unwrap();
    let veto = CapstanVeto { mu: MU, max_ratio: 5.0 };
    for seed in 0..3 {
        let cfg = TopoRrtConfig { capstan: Some(veto), ..Default::default() };
        let req = PlanRequest { scene: &scene, robot_radius: 0.05, start: tether.end(), goal, tether: Some(&tether) };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let path = TopoRrt::new(cfg).plan(&req, &StopCondition::time(60.0), &mut rng).unwrap().path;
        let (after, max, w) = ratios(&tether, &path);
        assert!(max < 5.0 && after < 5.0 && w < 0.95, "seed {seed}: {after} at the end, {max} along, |W| {w}");
    }
}
