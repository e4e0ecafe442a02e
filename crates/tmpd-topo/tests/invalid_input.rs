//! Scenes, settings and points that cannot be triangulated or walked are typed errors, never
//! panics or hangs.
#![allow(clippy::unwrap_used)]

use std::sync::Arc;
use tmpd_geom::{Bounds, Obstacle, Scene, Vec2};
use tmpd_topo::{FreeSpace, FreeSpaceConfig, SleeveArena, TetherState, TopoError};

fn scene_of(obstacles: Vec<Obstacle>) -> Scene {
    Scene::new(Bounds::square(1.0), obstacles)
}

fn one_circle() -> Arc<FreeSpace> {
    Arc::new(FreeSpace::new(&scene_of(vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.2)])).unwrap())
}

#[test]
fn a_non_finite_obstacle_is_an_error_not_a_hang() {
    let ok = Obstacle::circle(Vec2::new(0.5, 0.5), 0.1);
    // An infinite radius asked for an unbounded number of circle vertices.
    for bad in [
        Obstacle::circle(Vec2::new(0.0, 0.0), f64::INFINITY),
        Obstacle::circle(Vec2::new(f64::NAN, 0.0), 0.1),
        Obstacle::circle(Vec2::new(0.0, 0.0), f64::NAN),
        Obstacle::rect(Vec2::new(0.0, f64::NEG_INFINITY), Vec2::new(0.1, 0.1)),
        Obstacle::rect(Vec2::new(0.0, 0.0), Vec2::new(0.1, f64::NAN)),
    ] {
        let err = FreeSpace::new(&scene_of(vec![ok, bad])).unwrap_err();
        assert!(matches!(err, TopoError::NonFiniteObstacle { obstacle: 1 }), "{bad:?}: {err:?}");
    }
}

#[test]
fn a_non_positive_or_vanishing_obstacle_is_degenerate() {
    // A zero radius used to be triangulated as a single vertex that blocks nothing.
    for bad in [
        Obstacle::circle(Vec2::new(0.0, 0.0), 0.0),
        Obstacle::circle(Vec2::new(0.0, 0.0), -0.1),
        Obstacle::rect(Vec2::new(0.0, 0.0), Vec2::new(0.1, 0.0)),
        Obstacle::rect(Vec2::new(0.0, 0.0), Vec2::new(-0.1, 0.1)),
        // Sizes below the centre's precision round every vertex onto the centre.
        Obstacle::circle(Vec2::new(0.5, 0.5), 1e-20),
        Obstacle::rect(Vec2::new(0.5, 0.5), Vec2::new(1e-20, 1e-20)),
    ] {
        let err = FreeSpace::new(&scene_of(vec![bad])).unwrap_err();
        assert!(matches!(err, TopoError::DegenerateObstacle { obstacle: 0 }), "{bad:?}: {err:?}");
    }
}

#[test]
fn empty_inverted_or_non_finite_bounds_are_invalid() {
    let v = Vec2::new;
    for (min, max) in [
        (v(0.0, 0.0), v(0.0, 0.0)),
        (v(1.0, -1.0), v(-1.0, 1.0)),
        (v(-1.0, -1.0), v(1.0, -1.0)),
        (v(f64::NAN, -1.0), v(1.0, 1.0)),
        (v(-1.0, -1.0), v(f64::INFINITY, 1.0)),
    ] {
        let err = FreeSpace::new(&Scene::new(Bounds { min, max }, Vec::new())).unwrap_err();
        assert!(matches!(err, TopoError::InvalidBounds { .. }), "{min:?} {max:?}: {err:?}");
    }
}

#[test]
fn a_setting_out_of_range_is_an_invalid_config_not_a_hang() {
    let scene = scene_of(vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.2)]);
    let d = FreeSpaceConfig::default();
    // A zero sagitta asked for infinitely many circle vertices.
    for (cfg, name) in [
        (FreeSpaceConfig { sagitta: 0.0, ..d }, "sagitta"),
        (FreeSpaceConfig { sagitta: f64::NAN, ..d }, "sagitta"),
        (FreeSpaceConfig { depth: -1e-5, ..d }, "depth"),
        (FreeSpaceConfig { depth: f64::INFINITY, ..d }, "depth"),
        (FreeSpaceConfig { bounds_margin: f64::NAN, ..d }, "bounds_margin"),
    ] {
        let err = FreeSpace::with_config(&scene, &cfg).unwrap_err();
        assert!(matches!(err, TopoError::InvalidConfig { field, .. } if field == name), "{cfg:?}: {err:?}");
    }
}

#[test]
fn a_circle_too_large_for_the_sagitta_is_too_fine_to_polygonise() {
    let scene = scene_of(vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.2), Obstacle::circle(Vec2::new(0.0, 0.0), 1e6)]);
    let err = FreeSpace::new(&scene).unwrap_err();
    assert!(matches!(err, TopoError::PolygonTooFine { obstacle: 1, vertices, limit } if vertices > limit), "{err:?}");
    // A coarser sagitta polygonises the same circle.
    assert!(FreeSpace::with_config(&scene, &FreeSpaceConfig { sagitta: 1.0, ..Default::default() }).is_ok());
}

#[test]
fn a_coordinate_the_triangulator_cannot_hold_is_out_of_range() {
    let far = scene_of(vec![Obstacle::rect(Vec2::new(4e60, 0.0), Vec2::new(1e60, 0.1))]);
    let err = FreeSpace::new(&far).unwrap_err();
    assert!(matches!(err, TopoError::CoordinateOutOfRange { obstacle: Some(0), .. }), "{err:?}");
    // A nonzero coordinate below the triangulator's smallest magnitude, on the bounds.
    let tiny = Scene::new(Bounds { min: Vec2::new(-1.0, 1e-50), max: Vec2::new(1.0, 1.0) }, Vec::new());
    let cfg = FreeSpaceConfig { bounds_margin: 0.0, ..Default::default() };
    let err = FreeSpace::with_config(&tiny, &cfg).unwrap_err();
    assert!(matches!(err, TopoError::CoordinateOutOfRange { obstacle: None, .. }), "{err:?}");
}

#[test]
fn a_non_finite_point_is_reported_as_such_and_leaves_the_tether_unchanged() {
    let space = one_circle();
    let nan = Vec2::new(f64::NAN, 0.5);
    let inf = Vec2::new(0.5, f64::INFINITY);
    for bad in [nan, inf] {
        assert!(matches!(space.locate(bad), Err(TopoError::NonFinitePoint { .. })));
        assert!(matches!(TetherState::new(space.clone(), bad), Err(TopoError::NonFinitePoint { .. })));
        // A NaN in a walk used to read as touching a vertex (`Degenerate`).
        let path = [Vec2::new(0.5, 0.5), Vec2::new(0.6, 0.5), bad];
        assert!(matches!(space.homotopy_key(&path), Err(TopoError::NonFinitePoint { .. })));
        let mut tether = TetherState::new(space.clone(), Vec2::new(0.5, 0.5)).unwrap();
        tether.extend(&[Vec2::new(0.5, -0.5)]).unwrap();
        let before = (tether.history().to_vec(), tether.homotopy_key(), tether.taut());
        assert!(matches!(tether.extend(&path[1..]), Err(TopoError::NonFinitePoint { .. })));
        assert_eq!((tether.history().to_vec(), tether.homotopy_key(), tether.taut()), before);
        let mut arena = SleeveArena::new(space.clone());
        let root = arena.root(Vec2::new(0.5, 0.5)).unwrap();
        assert!(matches!(arena.step(root, Vec2::new(0.5, 0.5), bad), Err(TopoError::NonFinitePoint { .. })));
    }
}

#[test]
fn a_walk_to_a_point_far_outside_is_blocked_whatever_its_size() {
    // Past ~1e154 an orientation's products overflow to NaN: the walk must still say blocked.
    let space = one_circle();
    for far in [Vec2::new(3.0, 0.5), Vec2::new(1.7e308, 0.0), Vec2::new(-1e200, 1e200)] {
        let path = [Vec2::new(0.5, 0.5), far];
        assert!(matches!(space.homotopy_key(&path), Err(TopoError::SegmentBlocked { obstacle: None, .. })), "{far:?}");
        let mut tether = TetherState::new(space.clone(), path[0]).unwrap();
        assert!(matches!(tether.extend(&[far]), Err(TopoError::SegmentBlocked { obstacle: None, .. })), "{far:?}");
    }
}

#[test]
fn an_empty_scene_is_one_free_region_with_straight_tethers() {
    let space = Arc::new(FreeSpace::new(&scene_of(Vec::new())).unwrap());
    assert!(space.centers().is_empty());
    let (s, g) = (Vec2::new(-0.5, -0.5), Vec2::new(0.5, 0.5));
    let zigzag = vec![s, Vec2::new(0.9, -0.9), Vec2::new(-0.9, 0.9), g];
    let tether = TetherState::from_path(space.clone(), &zigzag).unwrap();
    assert_eq!(tether.taut(), vec![s, g]);
    assert_eq!(tether.homotopy_key(), space.homotopy_key(&[s, g]).unwrap());
    assert!(tether.winding().is_empty() && !tether.is_tangled(0.95));
    assert!(matches!(space.locate(Vec2::new(1.5, 0.0)), Err(TopoError::PointBlocked { obstacle: None, .. })));
}

#[test]
fn an_empty_path_is_an_empty_path_error() {
    let space = one_circle();
    assert!(matches!(space.homotopy_key(&[]), Err(TopoError::EmptyPath)));
    assert!(matches!(TetherState::from_path(space, &[]), Err(TopoError::EmptyPath)));
}
