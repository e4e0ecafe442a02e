//! The benchmark scene generator obeys the paper's rules; trials obey ours; both are seeded.
#![allow(clippy::unwrap_used)]

use tmpd_geom::{SceneGenConfig, Shape, TrialConfig, base_map, random_scene, sample_trial};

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
