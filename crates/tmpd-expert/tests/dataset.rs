//! Dataset generation: every draw has a bound, and what could not be found is a typed error.
#![allow(clippy::unwrap_used)]

use tmpd_expert::{ContextGenerator, DataConfig, DatasetError, generate_context};
use tmpd_geom::base_map;

fn config(contexts: usize, per_context: usize) -> DataConfig {
    DataConfig { contexts, per_context, ..DataConfig::default() }
}

#[test]
fn a_robot_radius_without_free_space_is_refused_before_any_context() {
    let scene = base_map("dense2d").unwrap();
    let mut cfg = config(2, 2);
    cfg.expert.robot_radius = 1.5;
    let err = ContextGenerator::new(&scene, &cfg).err();
    assert!(matches!(err, Some(DatasetError::NoFreeSpace { robot_radius }) if robot_radius == 1.5), "{err:?}");
    let err = generate_context(&scene, &cfg, 1, 0).err();
    assert!(matches!(err, Some(DatasetError::NoFreeSpace { .. })), "{err:?}");
}

#[test]
fn a_start_goal_distance_no_pair_can_have_fails_the_context() {
    let scene = base_map("dense2d").unwrap();
    let cfg = DataConfig { min_start_goal_distance: 3.0, ..config(1, 1) };
    let err = generate_context(&scene, &cfg, 1, 0).err();
    assert!(
        matches!(
            err,
            Some(DatasetError::NoStartGoalPair { context: 0, draws: ContextGenerator::MAX_DRAWS, min_distance })
                if min_distance == 3.0
        ),
        "{err:?}"
    );
}

#[test]
fn pairs_that_never_give_enough_trajectories_fail_the_context() {
    let scene = base_map("dense2d").unwrap();
    // No attempt per pair: every pair is replaced at once.
    let cfg = DataConfig { attempts_per_pair: 0, ..config(1, 1) };
    let err = generate_context(&scene, &cfg, 1, 4).err();
    assert!(
        matches!(
            err,
            Some(DatasetError::NoExpertTrajectories { context: 4, pairs: ContextGenerator::MAX_REPLACED_PAIRS, .. })
        ),
        "{err:?}"
    );
}

#[test]
fn one_generator_gives_the_contexts_of_generate_context() {
    let scene = base_map("dense2d").unwrap();
    let cfg = config(3, 2);
    let generator = ContextGenerator::new(&scene, &cfg).unwrap();
    for i in 0..3 {
        let c = generator.generate(7, i).unwrap();
        assert_eq!((c.index, c.trajectories.len()), (i, 2));
        assert_eq!(c, generate_context(&scene, &cfg, 7, i).unwrap());
        assert!(c.start.dist(c.goal) > cfg.min_start_goal_distance);
    }
}
