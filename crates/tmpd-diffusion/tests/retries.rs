//! The planners' retries: the prefixes that retrace a hand-made history (TMPD's unwinding
//! batches), and the retry logic, driven by a scripted prior that always predicts the straight
//! line between a sample's two ends — its samples are exactly those lines, so a query fails on cue.
#![allow(clippy::unwrap_used, missing_docs)]

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use std::sync::Arc;
use tmpd_diffusion::{MpdPlanner, ScriptedPrior, TmpdPlanner, retrace_prefixes};
use tmpd_geom::{Bounds, Obstacle, Scene, Vec2, polyline_length};
use tmpd_plan::{PlanError, PlanRequest, Planner, StopCondition};
use tmpd_topo::{DEFAULT_THRESHOLD, FreeSpace, TetherState};

const H: usize = 16;

/// The scripted prior of straight lines: its samples run straight from their start to the goal.
fn straight() -> Arc<ScriptedPrior> {
    Arc::new(ScriptedPrior::straight(H))
}

fn scene(obstacles: Vec<Obstacle>) -> Scene {
    Scene::new(Bounds::square(1.0), obstacles)
}

fn request<'a>(scene: &'a Scene, start: Vec2, goal: Vec2, tether: Option<&'a TetherState>) -> PlanRequest<'a> {
    PlanRequest { scene, robot_radius: 0.05, start, goal, tether }
}

#[test]
fn the_scripted_prior_samples_straight_lines() {
    let s = scene(vec![]);
    let (a, b) = (Vec2::new(-0.5, -0.5), Vec2::new(0.6, 0.3));
    let mut mpd = MpdPlanner::new(straight());
    let out = mpd.plan(&request(&s, a, b, None), &StopCondition::default(), &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    assert_eq!((out.stats.batches, out.stats.retries), (Some(1), Some(0)), "a free first batch needs no retry");
    for (j, p) in out.path.iter().enumerate() {
        let want = a + (b - a) * (j as f64 / (H - 1) as f64);
        assert!(p.dist(want) < 1e-3, "waypoint {j}: {p:?} vs {want:?}");
    }
}

#[test]
fn a_goal_no_sample_reaches_spends_every_retry_then_fails() {
    // The goal is walled in: no straight line, however repaired, gets there.
    let room = vec![
        Obstacle::rect(Vec2::new(0.5, 0.8), Vec2::new(0.3, 0.05)),
        Obstacle::rect(Vec2::new(0.5, 0.2), Vec2::new(0.3, 0.05)),
        Obstacle::rect(Vec2::new(0.2, 0.5), Vec2::new(0.05, 0.3)),
        Obstacle::rect(Vec2::new(0.8, 0.5), Vec2::new(0.05, 0.3)),
    ];
    let s = scene(room);
    let req = request(&s, Vec2::new(-0.6, -0.6), Vec2::new(0.5, 0.5), None);
    let mut mpd = MpdPlanner::new(straight());
    mpd.cfg.sampler.retries = 2;
    let err = mpd.plan(&req, &StopCondition::default(), &mut ChaCha8Rng::seed_from_u64(0)).unwrap_err();
    let n = mpd.cfg.sampler.samples * 3;
    assert!(matches!(err, PlanError::NoFreeSample { batches: 3, samples } if samples == n), "{err}");
    let mut tmpd = TmpdPlanner::new(straight());
    tmpd.cfg.sampler.retries = 2;
    let err = tmpd.plan(&req, &StopCondition::default(), &mut ChaCha8Rng::seed_from_u64(0)).unwrap_err();
    let n = tmpd.cfg.sampler.samples * 3;
    assert!(matches!(err, PlanError::NoFreeSample { batches: 3, samples } if samples == n), "{err}");
}

fn arc(r: f64, a0: f64, a1: f64) -> Vec<Vec2> {
    let n = (((a1 - a0).abs() / 0.05).ceil() as usize).max(2);
    (0..=n).map(|k| a0 + (a1 - a0) * k as f64 / n as f64).map(|a| Vec2::new(r * a.cos(), r * a.sin())).collect()
}

/// A tether wound ¾ turn counter-clockwise around a post, and a goal whose straight way winds it
/// on to 1.03 turns, past W_th.
struct Wound {
    scene: Scene,
    history: Vec<Vec2>,
    tether: TetherState,
    goal: Vec2,
}

fn wound() -> Wound {
    let scene = scene(vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.2)]);
    let history = arc(0.4, PI, 2.5 * PI);
    let tether = TetherState::from_path(Arc::new(FreeSpace::new(&scene).unwrap()), &history).unwrap();
    let goal = Vec2::new(0.8 * (190f64.to_radians()).cos(), 0.8 * (190f64.to_radians()).sin());
    Wound { scene, history, tether, goal }
}

#[test]
fn when_every_candidate_tangles_tmpd_unwinds_by_retracing_its_history() {
    // The tether has wound ¾ turn counter-clockwise around the post; the straight way on to the
    // goal winds it on to 1.03 turns, past W_th: the first batch (all that line) fails the veto.
    let Wound { scene: s, history, tether, goal } = wound();
    let robot = *history.last().unwrap();
    let req = request(&s, robot, goal, Some(&tether));
    let stop = StopCondition::default();

    let mut tmpd = TmpdPlanner::new(straight());
    tmpd.cfg.sampler.first_unwind = 0; // a plain first batch: its samples all tangle
    let out = tmpd.plan(&req, &stop, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    let decision = tmpd.last.as_ref().unwrap();
    assert_eq!((out.stats.retries, out.stats.retraced), (Some(1), Some(1)), "one unwinding retry suffices");
    assert_eq!(out.tangle_free, Some(true));
    assert!(decision.selection.tangle_free && decision.selection.max_abs_winding < DEFAULT_THRESHOLD);
    assert_eq!(out.path[0], robot);
    assert_eq!(out.path[1], history[history.len() - 2], "the chosen path backs up along the history");
    let mut after = tether.clone();
    after.extend(&out.path[1..]).unwrap();
    assert!(after.max_abs_winding() < DEFAULT_THRESHOLD, "{}", after.max_abs_winding());

    // Without unwinding, every retry draws the same tangling line: the retries are spent and the
    // back-end's fallback (the least wound candidate) is returned, flagged as not tangle-free.
    let mut plain = TmpdPlanner::new(straight());
    plain.cfg.unwind = false;
    let out = plain.plan(&req, &stop, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    let decision = plain.last.as_ref().unwrap();
    assert_eq!((out.stats.retries, out.stats.retraced), (Some(plain.cfg.sampler.retries), Some(0)));
    assert_eq!(out.tangle_free, Some(false), "the fallback is flagged");
    assert!(!decision.selection.tangle_free && decision.selection.max_abs_winding > DEFAULT_THRESHOLD);
    assert_eq!(decision.samples.len(), plain.cfg.sampler.samples * (1 + plain.cfg.sampler.retries));
}

#[test]
fn a_first_batch_with_unwinding_samples_needs_no_retry_where_the_direct_ones_tangle() {
    let Wound { scene: s, history, tether, goal } = wound();
    let robot = *history.last().unwrap();
    let req = request(&s, robot, goal, Some(&tether));
    let mut tmpd = TmpdPlanner::new(straight());
    tmpd.cfg.sampler.first_unwind = 16;
    let out = tmpd.plan(&req, &StopCondition::default(), &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    assert_eq!((out.stats.batches, out.stats.retries, out.stats.retraced), (Some(1), Some(0), Some(1)));
    assert_eq!(out.tangle_free, Some(true));
    assert_eq!(out.path[1], history[history.len() - 2], "the chosen path backs up along the history");
    // The first 70 − 16 samples are the direct line, the last 16 start on the retrace prefixes.
    let decision = tmpd.last.as_ref().unwrap();
    let n = tmpd.cfg.sampler.samples;
    assert_eq!(decision.samples.len(), n);
    let prefixes = retrace_prefixes(&tether, &s, 0.05);
    for (i, sample) in decision.samples.iter().enumerate() {
        assert_eq!(sample[0], robot);
        if i < n - 16 {
            assert_eq!(sample.len(), H, "sample {i} is direct");
        } else {
            let p = &prefixes[(i - (n - 16)) % prefixes.len()];
            assert_eq!(&sample[..p.len()], &p[..], "sample {i} retraces prefix {}", (i - (n - 16)) % prefixes.len());
        }
    }
    // At the first step (no history) there is nothing to unwind: a plain batch.
    let fresh = TetherState::new(Arc::new(FreeSpace::new(&s).unwrap()), robot).unwrap();
    let out = tmpd.plan(
        &request(&s, robot, goal, Some(&fresh)),
        &StopCondition::default(),
        &mut ChaCha8Rng::seed_from_u64(0),
    );
    assert_eq!(out.unwrap().stats.retraced, Some(0));
}

#[test]
fn a_stop_condition_ends_tmpd_between_batches_with_its_best_candidate() {
    // The same wound tether without unwinding: every batch tangles. A budget of two batches ends
    // the call after the second with the back-end's best-scored (tangling) candidate as `best`.
    let Wound { scene: s, history, tether, goal } = wound();
    let robot = *history.last().unwrap();
    let req = request(&s, robot, goal, Some(&tether));
    let mut plain = TmpdPlanner::new(straight());
    plain.cfg.unwind = false;
    let err = plain.plan(&req, &StopCondition::iterations(2), &mut ChaCha8Rng::seed_from_u64(0)).unwrap_err();
    match err {
        PlanError::Timeout { best: Some(best), iterations: 2, .. } => {
            assert_eq!((best[0], *best.last().unwrap()), (robot, goal));
            let mut after = tether.clone();
            after.extend(&best[1..]).unwrap();
            assert!(after.max_abs_winding() >= DEFAULT_THRESHOLD, "the best so far tangles");
        }
        e => panic!("{e}"),
    }
    // MPD stops likewise when no batch has a free sample: after the budget, with no best path.
    let walled = scene(vec![Obstacle::rect(Vec2::new(0.0, 0.0), Vec2::new(0.05, 0.9))]);
    let req = request(&walled, Vec2::new(-0.5, 0.0), Vec2::new(0.5, 0.0), None);
    let mut mpd = MpdPlanner::new(straight());
    let err = mpd.plan(&req, &StopCondition::iterations(3), &mut ChaCha8Rng::seed_from_u64(0)).unwrap_err();
    assert!(matches!(err, PlanError::Timeout { best: None, iterations: 3, .. }), "{err}");
}

#[test]
fn the_prefixes_retrace_the_history_and_the_longest_unwinds_it() {
    let scene = scene(vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.2)]);
    let space = Arc::new(FreeSpace::new(&scene).unwrap());
    // ¾ turn counter-clockwise around the obstacle (length 1.88 < the 2 m retraced).
    let history = arc(0.4, PI, 2.5 * PI);
    let tether = TetherState::from_path(space, &history).unwrap();
    let total = polyline_length(&history);
    let prefixes = retrace_prefixes(&tether, &scene, 0.05);
    assert_eq!(prefixes.len(), 8);
    for (k, p) in prefixes.iter().enumerate() {
        assert_eq!(p[0], *history.last().unwrap(), "each starts at the robot");
        let back: Vec<Vec2> = history.iter().rev().take(p.len()).copied().collect();
        assert_eq!(*p, back, "and walks the history back");
        let want = (k + 1) as f64 * total / 8.0;
        let len = polyline_length(p);
        assert!(len >= want - 1e-9 && len < want + 0.021, "prefix {k}: {len} vs {want}");
    }
    // Retracing all of it winds the tether back to nothing; half of it, by half.
    let mut back = tether.clone();
    back.extend(&prefixes[7][1..]).unwrap();
    assert!(back.max_abs_winding() < 0.01, "{}", back.max_abs_winding());
    let mut half = tether.clone();
    half.extend(&prefixes[3][1..]).unwrap();
    assert!((half.max_abs_winding() - 0.375).abs() < 0.02, "{}", half.max_abs_winding());
    // History points the robot cannot stand on (here: an obstacle grown over them) end no prefix.
    let blocked = Scene { obstacles: vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.37)], ..scene.clone() };
    assert!(retrace_prefixes(&tether, &blocked, 0.05).is_empty());
}

#[test]
fn with_topo_vgs_classes_in_the_pool_a_step_whose_samples_all_tangle_needs_no_retry() {
    // The same wound tether: without unwinding, every diffusion candidate tangles (above). With
    // Topo-VG's best classes among the candidates the back-end has a tangle-free one at once.
    let Wound { scene: s, history, tether, goal } = wound();
    let req = request(&s, *history.last().unwrap(), goal, Some(&tether));
    let mut tmpd = TmpdPlanner::new(straight());
    tmpd.cfg.unwind = false;
    tmpd.cfg.candidates = tmpd_diffusion::Candidates::DiffusionTopoVg;
    let out = tmpd.plan(&req, &StopCondition::default(), &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    assert_eq!(out.tangle_free, Some(true));
    assert_eq!((out.stats.retries, out.stats.chose_topo_vg), (Some(0), Some(true)));
    let d = tmpd.last.as_ref().unwrap();
    assert!(!d.topo_vg.is_empty() && d.topo_vg.len() <= tmpd.cfg.topo_vg_classes);
    assert_eq!(out.path, d.chosen());
    let mut after = tether.clone();
    after.extend(&out.path[1..]).unwrap();
    assert!(after.max_abs_winding() < DEFAULT_THRESHOLD, "{}", after.max_abs_winding());
    // The default is the paper's pool: diffusion only.
    assert_eq!(TmpdPlanner::new(straight()).cfg.candidates, tmpd_diffusion::Candidates::Diffusion);
}
