//! Simulation speed: a 200-particle cable, 2.2 m paid out, wrapped 1.25 turns around a post by the
//! robot, frictionless and with Coulomb friction (μ = 0.3 at the 8 passes `tmpd tether-sim --mu`
//! uses). Prints the real-time factor (simulated / wall-clock seconds) and substeps per second.

use criterion::{Criterion, criterion_group, criterion_main};
use std::f64::consts::PI;
use std::hint::black_box;
use tmpd_geom::{Bounds, Obstacle, Scene, Vec2};
use tmpd_tether::{CableConfig, simulate};

fn bench(c: &mut Criterion) {
    let scene = Scene::new(Bounds::square(1.0), vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.2)]);
    let mut path = vec![Vec2::new(-0.7, 0.0)];
    path.extend((0..=200).map(|k| {
        let a = PI - 2.5 * PI * k as f64 / 200.0;
        Vec2::new(0.45 * a.cos(), 0.45 * a.sin())
    }));
    let frictionless = CableConfig::default();
    let friction = CableConfig { friction: 0.3, iterations: CableConfig::FRICTION_PASSES, ..frictionless.clone() };
    let mut g = c.benchmark_group("cable");
    g.sample_size(10);
    for (name, cfg) in [("wrap_2m_200_particles", &frictionless), ("wrap_2m_200_particles_mu_0.3", &friction)] {
        let r = simulate(&scene, &path, &[], cfg, &mut |_| {}).expect("simulation");
        let r = &r[0];
        eprintln!(
            "{name}: cable {} particles, length {:.2} m, {} substeps, {:.2} s simulated in {:.4} s: {:.0}x real time, {:.0} substeps/s (agrees {}, hausdorff {:.4})",
            cfg.particles,
            r.cable_length,
            r.steps,
            r.sim_time_s,
            r.wall_time_s,
            r.sim_time_s / r.wall_time_s,
            r.steps as f64 / r.wall_time_s,
            r.agrees,
            r.hausdorff
        );
        g.bench_function(name, |b| {
            b.iter(|| simulate(black_box(&scene), &path, &[], cfg, &mut |_| {}).expect("simulation"))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
