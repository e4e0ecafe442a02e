//! Hand-made tether cases with known answers.
#![allow(clippy::unwrap_used)]

use std::f64::consts::{PI, TAU};
use std::sync::Arc;
use tmpd_geom::{Bounds, Obstacle, Scene, Vec2, polyline_length};
use tmpd_topo::{FreeSpace, TetherState, max_abs, winding_vector};

fn one_circle() -> Scene {
    Scene::new(Bounds::square(1.0), vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.2)])
}

fn arc(r: f64, from: f64, to: f64, n: usize) -> Vec<Vec2> {
    (0..=n).map(|i| from + (to - from) * i as f64 / n as f64).map(|t| Vec2::new(t.cos(), t.sin()) * r).collect()
}

#[test]
fn loop_of_1_2_turns_is_tangled_and_unwinding_untangles() {
    let space = Arc::new(FreeSpace::new(&one_circle()).unwrap());
    let mut path = arc(0.5, 0.0, 1.2 * TAU, 400);
    let mut t = TetherState::from_path(space.clone(), &path).unwrap();
    assert!((t.winding()[0] - 1.2).abs() < 1e-9);
    assert!(t.is_tangled(0.95));
    let taut = t.taut();
    assert!((max_abs(&winding_vector(&taut, space.centers())) - 1.2).abs() < 1e-9);
    // The taut tether hugs the circle: two tangents of length sqrt(0.5² − 0.2²) plus the wrapped arc.
    let tangent = (0.25f64 - 0.04).sqrt();
    let beta = (0.2f64 / 0.5).acos();
    let wrap = 1.2 * TAU - 2.0 * beta;
    let expected = 2.0 * tangent + 0.2 * wrap;
    assert!((polyline_length(&taut) - expected).abs() < 2e-3, "{} vs {expected}", polyline_length(&taut));
    // Unwind the same loop again.
    let back: Vec<Vec2> = arc(0.5, 1.2 * TAU, 0.0, 400);
    t.extend(&back).unwrap();
    assert!(t.max_abs_winding() < 1e-9);
    assert!(!t.is_tangled(0.95));
    let taut = t.taut();
    assert_eq!(taut.len(), 2, "{taut:?}");
    path.extend(back);
    assert_eq!(t.homotopy_key(), space.homotopy_key(&path).unwrap());
}

#[test]
fn half_turn_goes_around_one_side() {
    let space = Arc::new(FreeSpace::new(&one_circle()).unwrap());
    let path = arc(0.5, 0.0, PI, 50);
    let taut = TetherState::from_path(space, &path).unwrap().taut();
    let tangent = (0.25f64 - 0.04).sqrt();
    let beta = (0.2f64 / 0.5).acos();
    let expected = 2.0 * tangent + 0.2 * (PI - 2.0 * beta);
    assert!((polyline_length(&taut) - expected).abs() < 1e-4, "{}", polyline_length(&taut));
    assert_eq!(taut[0], path[0]);
    assert_eq!(*taut.last().unwrap(), *path.last().unwrap());
}

fn scene_of(obstacles: Vec<Obstacle>) -> Scene {
    Scene::new(Bounds::square(1.0), obstacles)
}

/// A closed loop around `c` of radius `r`, starting and ending at `c + (r, 0)` rotated by `phase`.
fn ring(c: Vec2, r: f64, turns: f64, phase: f64) -> Vec<Vec2> {
    (0..=200).map(|i| phase + turns * TAU * i as f64 / 200.0).map(|t| c + Vec2::new(t.cos(), t.sin()) * r).collect()
}

#[test]
fn the_exact_key_separates_a_commutator_loop_that_windings_cannot() {
    let (a, b) = (Vec2::new(-0.4, 0.0), Vec2::new(0.4, 0.0));
    let scene = scene_of(vec![Obstacle::circle(a, 0.1), Obstacle::circle(b, 0.1)]);
    let space = Arc::new(FreeSpace::new(&scene).unwrap());
    let o = Vec2::new(0.0, -0.5);
    // Loops around A and B from the base point o (via the point below each circle).
    let loop_at = |c: Vec2, turns: f64| {
        let mut p = vec![o];
        p.extend(ring(c, 0.3, turns, -PI / 2.0));
        p.push(o);
        p
    };
    let mut commutator = Vec::new();
    for (c, t) in [(a, 1.0), (b, 1.0), (a, -1.0), (b, -1.0)] {
        commutator.extend(loop_at(c, t));
    }
    let straight = vec![o, Vec2::new(0.0, -0.6)];
    commutator.push(Vec2::new(0.0, -0.6));
    let w = winding_vector(&commutator, space.centers());
    let w0 = winding_vector(&straight, space.centers());
    assert!(w.iter().zip(&w0).all(|(x, y)| (x - y).abs() < 1e-9), "same windings {w:?} {w0:?}");
    assert_ne!(space.homotopy_key(&commutator).unwrap(), space.homotopy_key(&straight).unwrap());
    // The taut tether of the commutator is not the straight segment: it is longer and wraps both.
    let taut = TetherState::from_path(space.clone(), &commutator).unwrap().taut();
    assert!(polyline_length(&taut) > 2.0);
}

#[test]
fn a_narrow_gap_is_used_only_if_the_path_uses_it() {
    // Two circles 2e-6 apart; one path slips through the gap, the other goes around the top one.
    let scene = scene_of(vec![
        Obstacle::circle(Vec2::new(0.0, 0.2), 0.2 - 1e-6),
        Obstacle::circle(Vec2::new(0.0, -0.2), 0.2 - 1e-6),
    ]);
    let space = Arc::new(FreeSpace::new(&scene).unwrap());
    let (s, g) = (Vec2::new(-0.5, 0.0), Vec2::new(0.5, 0.0));
    let through = vec![s, g];
    scene.check_path(&through, 0.0, 0.0).unwrap();
    let taut = TetherState::from_path(space.clone(), &through).unwrap().taut();
    assert_eq!(taut, through);
    let around = vec![s, Vec2::new(-0.5, 0.5), Vec2::new(0.5, 0.5), g];
    let taut = TetherState::from_path(space.clone(), &around).unwrap().taut();
    assert!(polyline_length(&taut) > 1.2 && polyline_length(&taut) < polyline_length(&around));
    assert!(taut.iter().all(|p| p.y >= -1e-12), "stays above the gap");
}

#[test]
fn grazing_paths_and_overlapping_obstacles() {
    // A segment tangent to a circle, one through a box corner, and two overlapping discs.
    let scene = scene_of(vec![
        Obstacle::circle(Vec2::new(0.0, 0.5), 0.2),
        Obstacle::rect(Vec2::new(0.0, -0.5), Vec2::new(0.1, 0.1)),
        Obstacle::circle(Vec2::new(-0.6, 0.0), 0.15),
        Obstacle::circle(Vec2::new(-0.45, 0.0), 0.15),
    ]);
    let space = Arc::new(FreeSpace::new(&scene).unwrap());
    let tangent = vec![Vec2::new(-0.5, 0.3), Vec2::new(0.5, 0.3)];
    assert_eq!(TetherState::from_path(space.clone(), &tangent).unwrap().taut(), tangent);
    let corner = vec![Vec2::new(-0.3, -0.3), Vec2::new(0.1, -0.4), Vec2::new(0.3, -0.5)];
    let t = TetherState::from_path(space.clone(), &corner).unwrap();
    assert_eq!(t.taut().len(), 3, "bends at the box corner {:?}", t.taut());
    assert!(t.taut()[1].dist(Vec2::new(0.1, -0.4)) < 1e-12);
    // Around the merged pair from below to above: the tether wraps their union.
    let around = vec![Vec2::new(-0.5, -0.3), Vec2::new(-0.9, -0.3), Vec2::new(-0.9, 0.3), Vec2::new(-0.5, 0.3)];
    let taut = TetherState::from_path(space.clone(), &around).unwrap().taut();
    assert!(scene.check_path(&taut, 0.0, tmpd_topo::PATH_TOLERANCE).is_ok());
    assert!(polyline_length(&taut) < polyline_length(&around));
    assert!(taut.iter().any(|p| p.x < -0.7), "goes around the far side of the pair");
}

#[test]
fn the_longest_the_taut_tether_gets_along_a_path_is_reached_at_a_vertex() {
    // The taut length is convex along each straight segment, so the vertices bound it: checked
    // against every segment cut into 50 pieces, on paths that wrap, unwrap and rewrap two posts.
    let scene = Scene::new(
        Bounds::square(1.0),
        vec![Obstacle::circle(Vec2::new(-0.3, 0.0), 0.15), Obstacle::rect(Vec2::new(0.35, 0.1), Vec2::new(0.1, 0.2))],
    );
    let space = Arc::new(FreeSpace::new(&scene).unwrap());
    let tether = TetherState::new(space, Vec2::new(-0.8, -0.7)).unwrap();
    let path = [
        (-0.8, -0.7),
        (-0.3, 0.5),
        (0.0, 0.0),
        (-0.3, -0.5),
        (-0.7, 0.2),
        (0.1, 0.6),
        (0.7, 0.2),
        (0.3, -0.6),
        (0.9, 0.7),
    ]
    .map(|(x, y)| Vec2::new(x, y));
    let at_vertices = tether.max_taut_length_along(&path).unwrap();
    let mut dense = vec![path[0]];
    for w in path.windows(2) {
        dense.extend((1..=50).map(|k| w[0].lerp(w[1], k as f64 / 50.0)));
    }
    let sampled = tether.max_taut_length_along(&dense).unwrap();
    assert!(sampled <= at_vertices + 1e-6, "{sampled} > {at_vertices}");
    assert!(sampled >= at_vertices - 1e-9, "the vertices are among the samples");
    // It is the largest of the lengths after each prefix, and the state is unchanged.
    let mut t = tether.clone();
    let mut longest = t.taut_length();
    for &p in &path[1..] {
        t.extend(&[p]).unwrap();
        longest = longest.max(t.taut_length());
    }
    assert!((longest - at_vertices).abs() < 1e-12);
    assert_eq!(tether.history().len(), 1);
}

#[test]
fn wrap_angles_are_the_arc_on_a_circle_and_the_turn_at_a_box_corner() {
    // Over the top of a post from (-0.8, 0) to (0.8, 0): the tether wraps the arc between the two
    // tangent points, π − 2·acos(R/d).
    let scene = Scene::new(Bounds::square(1.0), vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.3)]);
    let space = Arc::new(FreeSpace::new(&scene).unwrap());
    let hist: Vec<Vec2> =
        (0..=40).map(|i| PI * (1.0 - i as f64 / 40.0)).map(|t| Vec2::new(t.cos(), t.sin()) * 0.8).collect();
    let t = TetherState::from_path(space, &hist).unwrap();
    let want = PI - 2.0 * (0.3f64 / 0.8).acos();
    let got = t.wrap_angles();
    assert!((got[0] - want).abs() < 5e-3, "{} vs {want}", got[0]);
    assert!((t.capstan_ratio(0.3) - (0.3 * got[0]).exp()).abs() < 1e-12);
    // One contact, the post, wrapped clockwise (on the tether's right), entered from the anchor
    // and left towards the robot along the tangents.
    let c = t.contacts().unwrap();
    assert_eq!(c.len(), 1);
    assert!(c[0].obstacle == 0 && c[0].side == -1.0 && (c[0].wrap - got[0]).abs() < 1e-12, "{c:?}");
    let tangent = |p: Vec2, x: Vec2| ((p - x).dot(p) / (p.norm() * (p - x).norm())).abs() < 0.02;
    assert!(tangent(c[0].entry, hist[0]) && tangent(c[0].exit, hist[40]), "{c:?}");
    assert!(c[0].dir_in.cross(c[0].entry - hist[0]).abs() < 1e-12);
    assert_eq!(TetherState::new(t.space().clone(), hist[0]).unwrap().wrap_angles(), vec![0.0], "no contact, no wrap");
    assert_eq!(TetherState::from_path(t.space().clone(), &hist[..3]).unwrap().contacts(), Some(vec![]));
    // Round a box corner: the turn between the two straight pieces.
    let scene = Scene::new(Bounds::square(1.0), vec![Obstacle::rect(Vec2::new(0.0, 0.0), Vec2::new(0.2, 0.2))]);
    let space = Arc::new(FreeSpace::new(&scene).unwrap());
    let (a, c, r) = (Vec2::new(-0.6, 0.3), Vec2::new(0.2, 0.2), Vec2::new(0.3, -0.6));
    let t = TetherState::from_path(space, &[a, Vec2::new(0.4, 0.4), r]).unwrap();
    let (d1, d2) = (c - a, r - c);
    let want = d1.cross(d2).atan2(d1.dot(d2)).abs();
    let got = t.wrap_angles();
    assert!((got[0] - want).abs() < 1e-3, "{} vs {want}", got[0]);
    // One contact, at the corner, clockwise.
    let c = t.contacts().unwrap();
    assert!(c.len() == 1 && c[0].side == -1.0 && c[0].entry.dist(c[0].exit) < 1e-3, "{c:?}");
    assert!(c[0].exit.dist(Vec2::new(0.2, 0.2)) < 1e-3 && (c[0].wrap - got[0]).abs() < 1e-12, "{c:?}");
}

#[test]
fn the_tether_read_at_a_point_of_its_last_triangle_is_the_tether_moved_there() {
    // Round a post, then small moves from the robot: where the move stays in the sleeve's last
    // triangle, reading the tether there gives the moved tether's length and wrap; elsewhere, none.
    let space = Arc::new(FreeSpace::new(&one_circle()).unwrap());
    let t = TetherState::from_path(space, &arc(0.5, PI, 0.2, 60)).unwrap();
    let (mut inside, mut outside) = (0, 0);
    for i in 0..64 {
        let a = i as f64 * TAU / 64.0;
        for r in [0.002, 0.01, 0.05, 0.15, 0.4] {
            let x = t.end() + Vec2::new(a.cos(), a.sin()) * r;
            let mut moved = t.clone();
            if moved.extend(&[x]).is_err() {
                continue; // into the post
            }
            let same_triangle = moved.homotopy_key().0.last() == t.homotopy_key().0.last();
            match t.length_and_wrap_at(x) {
                Some((length, wrap)) => {
                    assert!(same_triangle, "{x:?} is read though it leaves the last triangle");
                    assert!((length - moved.taut_length()).abs() < 1e-12, "{x:?}: {length}");
                    let want: f64 = moved.wrap_angles().iter().sum();
                    assert!((wrap - want).abs() < 1e-12, "{x:?}: {wrap} vs {want}");
                    inside += 1;
                }
                None => {
                    assert!(!same_triangle, "{x:?} is in the last triangle but not read");
                    outside += 1;
                }
            }
        }
    }
    assert!(inside > 0 && outside > 0, "{inside} inside, {outside} outside");
}
