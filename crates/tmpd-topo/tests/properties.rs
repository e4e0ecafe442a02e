//! Property tests of the topology core (design: "Tests").
#![allow(clippy::unwrap_used)]

mod common;

use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use std::sync::Arc;
use tmpd_geom::{Vec2, polyline_length};
use tmpd_topo::{
    FreeSpace, PATH_TOLERANCE, TautReading, TetherState, winding_number, winding_number_atan2, winding_vector,
};

/// `cases` cases from a fixed seed, so CI is reproducible; `PROPTEST_CASES` and
/// `PROPTEST_RNG_SEED` override them for deeper searches.
fn cfg(cases: u32) -> ProptestConfig {
    let env = ProptestConfig::default();
    let set = |var| std::env::var_os(var).is_some();
    ProptestConfig {
        cases: if set("PROPTEST_CASES") { env.cases } else { cases },
        rng_seed: if set("PROPTEST_RNG_SEED") { env.rng_seed } else { RngSeed::Fixed(0) },
        failure_persistence: None,
        ..env
    }
}

/// Two readings equal to the bit: length, wrap and last free piece.
fn same_reading(a: TautReading, b: TautReading) -> Result<(), TestCaseError> {
    prop_assert_eq!((a.length.to_bits(), a.wrap.to_bits()), (b.length.to_bits(), b.wrap.to_bits()));
    prop_assert_eq!(a.last_piece, b.last_piece);
    Ok(())
}

/// Interior vertices where the polyline turns: `(prev, bend, next)`.
fn bends(p: &[Vec2]) -> impl Iterator<Item = (Vec2, Vec2, Vec2)> + '_ {
    p.windows(3)
        .filter(|w| (w[1] - w[0]).cross(w[2] - w[1]).abs() > 1e-12 * (w[1] - w[0]).norm() * (w[2] - w[1]).norm())
        .map(|w| (w[0], w[1], w[2]))
}

proptest! {
    #![proptest_config(cfg(256))]

    #[test]
    fn a_closed_loop_winds_an_integer_number_of_times(
        pts in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0), 3..40),
        o in (-1.0f64..1.0, -1.0f64..1.0),
    ) {
        let mut p: Vec<Vec2> = pts.iter().map(|&(x, y)| Vec2::new(x, y)).collect();
        p.push(p[0]);
        let o = Vec2::new(o.0, o.1);
        let w = winding_number(&p, o);
        prop_assert!((w - w.round()).abs() < 1e-9, "{w}");
        prop_assert!((w - winding_number_atan2(&p, o)).abs() < 1e-9);
    }

    #[test]
    fn the_winding_sweep_equals_the_sum_of_atan2(
        pts in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0), 0..60),
        centers in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0), 0..30),
    ) {
        let p: Vec<Vec2> = pts.iter().map(|&(x, y)| Vec2::new(x, y)).collect();
        let c: Vec<Vec2> = centers.iter().map(|&(x, y)| Vec2::new(x, y)).collect();
        let w = winding_vector(&p, &c);
        prop_assert_eq!(w.len(), c.len());
        for (wi, &ci) in w.iter().zip(&c) {
            prop_assert!((wi - winding_number_atan2(&p, ci)).abs() < 1e-9);
        }
    }
}

proptest! {
    #![proptest_config(cfg(160))]

    #[test]
    fn the_taut_tether_is_homotopic_free_short_idempotent_and_bends_on_obstacles(scene_seed in 0u64..1000, path_seed in 0u64..10_000) {
        let scene = common::scene(scene_seed);
        let space = Arc::new(FreeSpace::new(&scene).unwrap());
        let path = common::test_path(&scene, path_seed);
        let tether = TetherState::from_path(space.clone(), &path).unwrap();
        let taut = tether.taut();
        // Same ends, exactly.
        prop_assert_eq!(taut[0], path[0]);
        prop_assert_eq!(*taut.last().unwrap(), *path.last().unwrap());
        // Homotopic: the exact key and the winding vector agree.
        prop_assert_eq!(space.homotopy_key(&taut).unwrap(), tether.homotopy_key());
        let taut_winding = winding_vector(&taut, space.centers());
        prop_assert_eq!(taut_winding.len(), tether.winding().len());
        for (a, b) in taut_winding.iter().zip(tether.winding()) {
            prop_assert!((a - b).abs() < 1e-9);
        }
        // Collision-free within the chord tolerance, never longer.
        prop_assert!(scene.check_path(&taut, 0.0, PATH_TOLERANCE).is_ok());
        prop_assert!(polyline_length(&taut) <= polyline_length(&path) + 1e-9);
        // Every bend rests on an obstacle and turns around it (locally taut, hence the shortest
        // path of its class).
        for (a, b, c) in bends(&taut) {
            let (d, i) = scene.sdf(b, 0.0);
            prop_assert!(d.abs() <= 1e-4, "bend {:?} at {}", b, d);
            let center = scene.obstacles[i.unwrap()].shape.center();
            prop_assert!((b - a).cross(c - b) * (b - a).cross(center - a) > 0.0, "bend {:?} turns away from its obstacle", b);
        }
        // Idempotent.
        let again = TetherState::from_path(space.clone(), &taut).unwrap().taut();
        prop_assert_eq!(again.len(), taut.len());
        prop_assert!(again.iter().zip(&taut).all(|(a, b)| a.dist(*b) < 1e-12));
    }

    #[test]
    fn incremental_updates_equal_from_scratch(scene_seed in 0u64..1000, path_seed in 0u64..10_000, cut in 1usize..8) {
        let scene = common::scene(scene_seed);
        let space = Arc::new(FreeSpace::new(&scene).unwrap());
        let path = common::test_path(&scene, path_seed);
        let mut inc = TetherState::new(space.clone(), path[0]).unwrap();
        let chunk = (path.len() / cut).max(1);
        for piece in path[1..].chunks(chunk) {
            inc.extend(piece).unwrap();
        }
        let scratch = TetherState::from_path(space.clone(), &path).unwrap();
        prop_assert_eq!(inc.homotopy_key(), scratch.homotopy_key());
        prop_assert_eq!(inc.taut(), scratch.taut());
        prop_assert_eq!(inc.winding().len(), scratch.winding().len());
        for (a, b) in inc.winding().iter().zip(scratch.winding()) {
            prop_assert!((a - b).abs() < 1e-9);
        }
        // Hom(hist ∪ τ) = Hom(Hom(hist) ∪ τ): replacing the history by its taut tether changes nothing.
        let (head, tail) = path.split_at(path.len() / 2);
        let mut via_taut = TetherState::from_path(space.clone(), &TetherState::from_path(space.clone(), head).unwrap().taut()).unwrap();
        via_taut.extend(tail).unwrap();
        prop_assert_eq!(via_taut.homotopy_key(), scratch.homotopy_key());
        let (short, long) = (via_taut.taut(), scratch.taut());
        prop_assert_eq!(short.len(), long.len(), "{:?} vs {:?}", short, long);
        prop_assert!(short.iter().zip(&long).all(|(a, b)| a.dist(*b) < 1e-12), "{:?} vs {:?}", short, long);
        prop_assert!((polyline_length(&short) - polyline_length(&long)).abs() < 1e-12);
        // A segment and its reverse give back the same state.
        let mut there_and_back = scratch.clone();
        let back: Vec<Vec2> = tail.iter().rev().skip(1).chain(head.last()).copied().collect();
        there_and_back.extend(&back).unwrap();
        let reference = TetherState::from_path(space, head).unwrap();
        prop_assert_eq!(there_and_back.homotopy_key(), reference.homotopy_key());
        prop_assert_eq!(there_and_back.taut(), reference.taut());
    }

    #[test]
    fn a_search_tether_reads_what_the_tether_reads_to_the_bit(
        scene_seed in 0u64..1000,
        path_seed in 0u64..10_000,
        cut in 1usize..8,
    ) {
        // A `SearchTether` keeps no winding vector; everything else it reads is the tether's, at
        // every vertex, from a copy made mid-path on; and its last free piece is the taut
        // tether's.
        let scene = common::scene(scene_seed);
        let space = Arc::new(FreeSpace::new(&scene).unwrap());
        let path = common::test_path(&scene, path_seed);
        let cut = cut.min(path.len() - 1);
        let mut t = TetherState::from_path(space, &path[..cut]).unwrap();
        let mut s = t.for_search();
        for &p in &path[cut..] {
            t.extend(&[p]).unwrap();
            s.extend(&[p]).unwrap();
            s = s.copy();
            let a = t.reading();
            same_reading(a, s.reading())?;
            prop_assert_eq!(t.homotopy_key(), s.homotopy_key());
            prop_assert_eq!(s.sleeve(), &s.homotopy_key().0[..]);
            let taut = t.taut();
            prop_assert_eq!(&taut, &s.taut());
            let n = taut.len();
            prop_assert_eq!(a.last_piece, taut[n - 1] - taut[n - 2]);
        }
    }

    #[test]
    fn a_tether_read_at_a_point_of_its_last_triangle_reads_as_one_moved_there_to_the_bit(
        scene_seed in 0u64..1000,
        path_seed in 0u64..10_000,
        step in 0.005f64..0.1,
    ) {
        // Short moves along the path (an RRT's steps), read from a copy made some moves before:
        // where every move since lies in the copy's last triangle, `reading_at` on the copy gives
        // what extending the tether there gives.
        let scene = common::scene(scene_seed);
        let space = Arc::new(FreeSpace::new(&scene).unwrap());
        let path = common::test_path(&scene, path_seed);
        let mut t = TetherState::new(space, path[0]).unwrap().for_search();
        // The moves since `source` was copied, and whether they all stayed in its last triangle.
        let (mut source, mut since, mut inside, mut chained) = (t.copy(), 0, true, 0);
        for w in path.windows(2) {
            let n = (w[0].dist(w[1]) / step).ceil().max(1.0) as usize;
            for k in 1..=n {
                let p = w[0] + (w[1] - w[0]) * (k as f64 / n as f64);
                let at = source.reading_at(p);
                prop_assert_eq!(at.is_some(), source.holds(p));
                inside &= at.is_some();
                since += 1;
                t.extend(&[p]).unwrap();
                if inside {
                    same_reading(at.unwrap(), t.reading())?;
                    chained += usize::from(since > 1);
                } else {
                    (source, since, inside) = (t.copy(), 0, true);
                }
            }
        }
        prop_assert!(chained > 0, "no two moves stayed in one triangle");
    }

    #[test]
    fn the_drawings_kept_between_extensions_give_what_a_fresh_drawing_gives_to_the_bit(
        scene_seed in 0u64..1000,
        path_seed in 0u64..10_000,
        back in 1usize..12,
    ) {
        // Vertex by vertex, then back along the path (the fixed path pops) and on again from a
        // search copy: the length and wrap read through the kept drawings equal the taut tether's
        // drawn anew, and the winding equals `winding_vector` of each extension added up.
        let scene = common::scene(scene_seed);
        let space = Arc::new(FreeSpace::new(&scene).unwrap());
        let path = common::test_path(&scene, path_seed);
        let back: Vec<Vec2> = path.iter().rev().skip(1).take(back).copied().collect();
        let mut t = TetherState::new(space.clone(), path[0]).unwrap();
        let mut winding = vec![0.0; space.centers().len()];
        let moves = path[1..].iter().chain(&back).chain(path.iter().rev().take(back.len() + 1).rev().skip(1));
        for (k, &p) in moves.enumerate() {
            let start = t.end();
            if k == path.len() - 1 + back.len() {
                t = t.search_copy();
            }
            t.extend(&[p]).unwrap();
            for (w, d) in winding.iter_mut().zip(winding_vector(&[start, p], space.centers())) {
                *w += d;
            }
            let (length, wrap) = t.length_and_wrap();
            prop_assert_eq!(length.to_bits(), polyline_length(&t.taut()).to_bits());
            prop_assert_eq!(wrap.to_bits(), t.wrap_angles().iter().sum::<f64>().to_bits());
            prop_assert!(t.winding().iter().zip(&winding).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
    }
}
