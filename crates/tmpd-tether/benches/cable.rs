//! Simulation speed: a cable of 200 particles (≈ 2 m paid out) dragged around a dense2d scene.
//! Prints the real-time factor (simulated seconds per wall-clock second) and substeps per second.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tmpd_geom::{Vec2, base_map, random_walk};
use tmpd_tether::{CableConfig, simulate};

fn bench(c: &mut Criterion) {
    let scene = base_map("dense2d").expect("dense2d");
    // A collision-free random walk among the obstacles of dense2d (seeded).
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let path = random_walk(&scene, &mut rng, Vec2::new(-0.9, -0.9), 80, 0.05, 0.05);
    let cfg = CableConfig::default();
    let r = simulate(&scene, &path, &[], &cfg, &mut |_| {}).expect("simulation");
    let r = &r[0];
    eprintln!(
        "cable {} particles, length {:.2} m, {} substeps, {:.2} s simulated in {:.4} s: {:.0}x real time, {:.0} substeps/s (agrees {}, hausdorff {:.4})",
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
    let mut g = c.benchmark_group("cable");
    g.sample_size(10);
    g.bench_function("simulate_2m_200_particles", |b| {
        b.iter(|| simulate(black_box(&scene), &path, &[], &cfg, &mut |_| {}).expect("simulation"))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
