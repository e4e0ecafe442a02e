//! The benchmark scene generator obeys the paper's rules; trials obey ours; both are seeded.
#![allow(clippy::unwrap_used)]

use tmpd_geom::{GeomError, SceneGenConfig, Shape, TrialConfig, Vec2, base_map, random_scene, sample_trial};

#[test]
fn random_scenes_follow_the_paper() {
    let base = base_map("dense2d").unwrap();
    let base_circles: Vec<_> = base.obstacles.iter().filter(|o| matches!(o.shape, Shape::Circle { .. })).collect();
    let cfg = SceneGenConfig::default();
    let mut removed_any = false;
    for seed in 0..200 {
        let s = random_scene(&base, &cfg, seed);
        assert_eq!(s, random_scene(&base, &cfg, seed), "deterministic");
        let fixed: Vec<_> = s.obstacles.iter().filter(|o| o.fixed == Some(true)).collect();
        let added: Vec<_> = s.obstacles.iter().filter(|o| o.fixed == Some(false)).collect();
        assert_eq!(fixed.len() + added.len(), s.obstacles.len());
        // Base circles only (boxes dropped), a subset of at least half of them.
        assert!(fixed.iter().all(|o| base_circles.iter().any(|b| b.shape == o.shape)));
        assert!(fixed.len() * 2 >= base_circles.len());
        removed_any |= fixed.len() < base_circles.len();
        let (mut circles, mut boxes) = (0, 0);
        for (k, o) in s.obstacles.iter().enumerate().filter(|(_, o)| o.fixed == Some(false)) {
            let c = o.shape.center();
            assert!(c.x.abs() <= 0.9 && c.y.abs() <= 0.9);
            match o.shape {
                Shape::Circle { radius, .. } => {
                    circles += 1;
                    assert!((0.08..=0.11).contains(&radius));
                }
                Shape::Box { half_extents, .. } => {
                    boxes += 1;
                    assert!((0.075..=0.09).contains(&half_extents.x) && (0.075..=0.09).contains(&half_extents.y));
                }
            }
            // Spacing to every obstacle placed before it (base circles and earlier additions).
            assert!(s.obstacles[..k].iter().all(|p| p.shape.center().dist(c) >= 0.3));
        }
        assert!(circles <= 12 && boxes <= 12 && circles + boxes > 0);
    }
    assert!(removed_any);
    assert_ne!(random_scene(&base, &cfg, 1), random_scene(&base, &cfg, 2));
}

#[test]
fn trials_are_free_and_spaced() {
    let base = base_map("dense2d").unwrap();
    let cfg = TrialConfig::default();
    for seed in 0..50 {
        let s = random_scene(&base, &SceneGenConfig::default(), seed);
        let t = sample_trial(&s, &cfg, seed).unwrap();
        assert_eq!(t, sample_trial(&s, &cfg, seed).unwrap());
        assert_eq!(t.waypoints.len(), 5);
        let all: Vec<_> = std::iter::once(t.anchor).chain(t.waypoints.iter().copied()).collect();
        for (i, p) in all.iter().enumerate() {
            assert!(s.point_is_free(*p, 0.05));
            if i > 0 {
                assert!(p.dist(all[i - 1]) > 1.0);
            }
            assert!(all[..i].iter().all(|q| q.dist(*p) >= 0.3));
        }
    }
}

#[test]
fn trials_are_those_drawn_before_the_shared_component_grid() {
    // The benchmark tables depend on these: the trial of seed 1 on random dense2d scene 0, as
    // drawn before the trial sampler and the dataset shared one free-space grid.
    let s = random_scene(&base_map("dense2d").unwrap(), &SceneGenConfig::default(), 0);
    let t = sample_trial(&s, &TrialConfig::default(), 1).unwrap();
    assert_eq!(t.anchor, Vec2::new(-0.1950286726703041, -0.8392325821404363));
    assert_eq!(t.waypoints[0], Vec2::new(-0.5531582482021746, 0.9062732772041318));
    assert_eq!(t.waypoints[4], Vec2::new(-0.893614597617781, 0.44392161437410227));
}

#[test]
fn a_robot_radius_without_free_space_is_refused_at_once() {
    let s = base_map("dense2d").unwrap();
    let cfg = TrialConfig { robot_radius: 1.5, ..TrialConfig::default() };
    let err = sample_trial(&s, &cfg, 0).err();
    assert!(matches!(err, Some(GeomError::NoFreeSpace { robot_radius: 1.5 })), "{err:?}");
}

#[test]
fn a_reach_resolution_without_a_usable_lattice_is_refused() {
    let s = base_map("dense2d").unwrap();
    for reach_resolution in [0.0, -0.01, f64::NAN, 1e-6] {
        let cfg = TrialConfig { reach_resolution, ..TrialConfig::default() };
        let err = sample_trial(&s, &cfg, 0).err();
        assert!(
            matches!(&err, Some(GeomError::Field { field, .. }) if field == "reach_resolution"),
            "{reach_resolution}: {err:?}"
        );
    }
}
