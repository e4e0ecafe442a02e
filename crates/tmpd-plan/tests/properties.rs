//! Property tests of the planners: on random benchmark scenes and queries, a planned path is
//! collision-free at the requested radius (exact segment tests) and runs from the start to the
//! goal, and a topology-aware planner's path keeps the tether below the threshold.
#![allow(clippy::unwrap_used, missing_docs)]

use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;
use tmpd_geom::{SceneGenConfig, TrialConfig, base_map, random_scene, sample_trial};
use tmpd_plan::{PlanRequest, Planner, RrtConnect, StopCondition, TopoRrt};
use tmpd_topo::{FreeSpace, TetherState};

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    #[test]
    fn a_planned_path_is_collision_free(seed in 0u64..10_000, radius in 0.02f64..0.06, aware in any::<bool>()) {
        let scene = random_scene(&base_map("dense2d").unwrap(), &SceneGenConfig::default(), seed);
        let cfg = TrialConfig { robot_radius: radius, waypoints: 1, ..TrialConfig::default() };
        let trial = sample_trial(&scene, &cfg, seed);
        prop_assume!(trial.is_ok(), "no trial for this radius");
        let trial = trial.unwrap();
        let tether = TetherState::new(Arc::new(FreeSpace::new(&scene).unwrap()), trial.anchor).unwrap();
        let req = PlanRequest { scene: &scene, robot_radius: radius, start: trial.anchor, goal: trial.waypoints[0], tether: Some(&tether) };
        let mut planner: Box<dyn Planner> = if aware { Box::new(TopoRrt::default()) } else { Box::new(RrtConnect::default()) };
        let out = planner.plan(&req, &StopCondition::time(20.0), &mut ChaCha8Rng::seed_from_u64(seed));
        // A typed failure is within the contract; the property is about found paths (proptest
        // fails the test when too many cases are rejected).
        prop_assume!(out.is_ok(), "no path found");
        let out = out.unwrap();
        prop_assert_eq!(out.path.first(), Some(&req.start));
        prop_assert_eq!(out.path.last(), Some(&req.goal));
        for w in out.path.windows(2) {
            prop_assert!(scene.segment_is_free(w[0], w[1], radius), "segment {:?} collides at radius {}", w, radius);
        }
        if aware {
            let mut after = tether.clone();
            after.extend(&out.path).unwrap();
            prop_assert!(!after.is_tangled(0.95));
        }
    }
}
