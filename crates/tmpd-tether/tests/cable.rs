//! The cable simulator: wraps stay wrapped, unwinds unwind, nothing tunnels, energy stays bounded,
//! and the settled cable matches the taut tether.

use std::f64::consts::PI;
use tmpd_geom::{Bounds, Obstacle, Scene, Vec2};
use tmpd_tether::{Cable, CableConfig, SimReport, TetherError, simulate};

fn scene(obstacles: Vec<Obstacle>) -> Scene {
    Scene::new(Bounds::square(1.0), obstacles)
}

/// From the anchor (−0.7, 0) onto a circle of radius 0.45 around the origin, `turns` turns
/// clockwise (starting at angle π), then `back` turns back.
fn loop_path(turns: f64, back: f64) -> Vec<Vec2> {
    let mut p = vec![Vec2::new(-0.7, 0.0)];
    let r = 0.45;
    let n = 200;
    for k in 0..=n {
        let a = PI - 2.0 * PI * turns * k as f64 / n as f64;
        p.push(Vec2::new(r * a.cos(), r * a.sin()));
    }
    let end = PI - 2.0 * PI * turns;
    for k in 1..=n {
        let a = end + 2.0 * PI * back * k as f64 / n as f64;
        p.push(Vec2::new(r * a.cos(), r * a.sin()));
    }
    p
}

fn run(scene: &Scene, path: &[Vec2], cfg: &CableConfig) -> SimReport {
    let mut reports = simulate(scene, path, &[], cfg, &mut |_| {}).expect("simulation runs");
    let r = reports.pop().expect("one report");
    eprintln!(
        "agrees {} hausdorff {:.4} steps {} sim {:.2} s wall {:.3} s settled {} length {:.3} taut {:.3} clearance {:.4}",
        r.agrees,
        r.hausdorff,
        r.steps,
        r.sim_time_s,
        r.wall_time_s,
        r.settled,
        r.cable_length,
        r.taut_length,
        r.min_clearance
    );
    r
}

fn winding_about_origin(points: &[[f64; 2]]) -> f64 {
    points
        .windows(2)
        .map(|w| (w[0][0] * w[1][1] - w[0][1] * w[1][0]).atan2(w[0][0] * w[1][0] + w[0][1] * w[1][1]))
        .sum::<f64>()
        / (2.0 * PI)
}

#[test]
fn a_hand_made_wrap_ends_wrapped() {
    let s = scene(vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.2)]);
    let r = run(&s, &loop_path(1.25, 0.0), &CableConfig::default());
    assert!(r.agrees && r.settled);
    assert!(r.hausdorff <= 0.02, "hausdorff {}", r.hausdorff);
    assert!(r.min_clearance >= 0.0);
    let w = winding_about_origin(&r.cable);
    assert!(w < -1.0, "the cable winds {w} turns (clockwise wrap expected)");
}

#[test]
fn an_unwind_ends_unwound() {
    let s = scene(vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.2)]);
    let r = run(&s, &loop_path(1.25, 1.25), &CableConfig::default());
    assert!(r.agrees && r.settled);
    assert!(r.hausdorff <= 0.02, "hausdorff {}", r.hausdorff);
    let w = winding_about_origin(&r.cable);
    assert!(w.abs() < 0.5, "the cable still winds {w} turns");
}

#[test]
fn nothing_tunnels_at_the_fastest_supported_speed() {
    // A box and a circle close together; the robot circles both at the top speed.
    let s = scene(vec![
        Obstacle::circle(Vec2::new(-0.1, 0.0), 0.12),
        Obstacle::rect(Vec2::new(0.2, 0.05), Vec2::new(0.1, 0.15)),
    ]);
    let cfg = CableConfig { speed: CableConfig::MAX_SPEED, ..CableConfig::default() };
    let r = run(&s, &loop_path(2.0, 0.5), &cfg);
    assert!(r.min_clearance >= 0.0, "a segment entered an obstacle: clearance {}", r.min_clearance);
    assert!(r.agrees);
    assert!(r.hausdorff <= 0.02, "hausdorff {}", r.hausdorff);
}

#[test]
fn energy_stays_bounded_and_the_cable_comes_to_rest() {
    let s = scene(vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.2)]);
    let cfg = CableConfig::default();
    let path = loop_path(0.75, 0.0);
    let mut cable = Cable::new(&s, path[0], &cfg).expect("cable");
    let mut peak: f64 = 0.0;
    cable.follow(&path, &mut |c| peak = peak.max(c.kinetic_energy())).expect("follow");
    // Bounded by the robot's own motion: no particle is faster than max_move per substep.
    let n = cfg.particles as f64;
    let vmax = cfg.max_move / cfg.max_substep.min(cfg.max_move / cfg.speed);
    assert!(peak.is_finite() && peak <= 0.5 * n * vmax * vmax, "peak kinetic energy {peak}");
    let mut settle_peak: f64 = 0.0;
    let settle = cable.settle(&mut |c| settle_peak = settle_peak.max(c.kinetic_energy()));
    assert!(settle.converged);
    // Settling only dissipates: never more energy than the motion had, and at rest a taut cable
    // keeps no more than a substep-scale jitter (rms particle speed below 10 cm/s, i.e. under
    // 0.4 mm per substep).
    assert!(settle_peak <= peak, "energy grew while settling: {settle_peak} > {peak}");
    let end = cable.kinetic_energy();
    assert!(end <= 0.5 * n * 0.1 * 0.1, "kinetic energy at rest {end}");
    assert!(cable.points().iter().all(|p| p.is_finite()));
}

#[test]
fn the_same_input_gives_the_same_cable() {
    let s = scene(vec![Obstacle::rect(Vec2::new(0.0, 0.0), Vec2::new(0.15, 0.1))]);
    let a = run(&s, &loop_path(0.6, 0.0), &CableConfig::default());
    let b = run(&s, &loop_path(0.6, 0.0), &CableConfig::default());
    assert_eq!(a.cable, b.cable);
}

#[test]
fn bad_inputs_are_clear_errors() {
    let s = scene(vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.2)]);
    let cfg = CableConfig { max_move: 0.01, ..CableConfig::default() };
    let e = Cable::new(&s, Vec2::new(-0.7, 0.0), &cfg).err().expect("max_move ≥ radius is refused");
    assert!(matches!(e, TetherError::Config { field: "max_move", .. }), "{e}");
    let e = Cable::new(&s, Vec2::new(0.1, 0.0), &CableConfig::default()).err().expect("anchor inside");
    assert!(matches!(e, TetherError::Blocked { .. }), "{e}");
    let through = [Vec2::new(-0.7, 0.0), Vec2::new(0.7, 0.0)];
    let e = simulate(&s, &through, &[], &CableConfig::default(), &mut |_| {}).expect_err("path through the obstacle");
    assert!(e.to_string().contains("obstacle 0"), "{e}");
    let nan = [Vec2::new(-0.7, 0.0), Vec2::new(f64::NAN, 0.0)];
    assert!(simulate(&s, &nan, &[], &CableConfig::default(), &mut |_| {}).is_err());
}
