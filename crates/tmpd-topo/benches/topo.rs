//! Topology benchmarks: winding vector, taut tether from scratch, incremental append, homotopy key
//! and triangulation, on the dense2d map (30 obstacles) with a 5 × 64-point history and a 64-point
//! candidate; and the history's contacts followed through the candidate's moves, beside its search
//! copy extended by them and read once (what following spares Topo-RRT's checks).
//!
//! `cargo bench -p tmpd-topo`

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::sync::Arc;
use tmpd_geom::{Vec2, base_map};
use tmpd_topo::{ContactStacks, FreeSpace, TetherState, winding_vector};

fn setup() -> (tmpd_geom::Scene, Vec<Vec2>, Vec<Vec2>) {
    let scene = base_map("dense2d").expect("embedded map");
    assert_eq!(scene.obstacles.len(), 30);
    let mut rng = common::rng(7);
    let start = common::free_point(&scene, &mut rng);
    let history = common::wander(&scene, &mut rng, start, 5 * 64 - 1, 0.03);
    assert_eq!(history.len(), 320);
    let end = *history.last().expect("non-empty");
    let candidate = common::wander(&scene, &mut rng, end, 64, 0.03);
    (scene, history, candidate)
}

fn benches(c: &mut Criterion) {
    let (scene, history, candidate) = setup();
    let space = Arc::new(FreeSpace::new(&scene).expect("triangulates"));
    let mut all = history.clone();
    all.extend_from_slice(&candidate[1..]);
    let centers = space.centers().to_vec();
    let state = TetherState::from_path(space.clone(), &history).expect("free path");

    c.bench_function("winding_vector 384 pts x 30 obstacles", |b| b.iter(|| winding_vector(black_box(&all), &centers)));
    c.bench_function("taut tether from scratch (384 pts)", |b| {
        b.iter(|| TetherState::from_path(space.clone(), black_box(&all)).expect("free").taut())
    });
    c.bench_function("incremental append of 64 pts + taut", |b| {
        b.iter(|| {
            let mut s = state.clone();
            s.extend(black_box(&candidate)).expect("free");
            s.taut()
        })
    });
    c.bench_function("homotopy key (384 pts)", |b| b.iter(|| space.homotopy_key(black_box(&all)).expect("free")));
    let contacts = state.contacts().expect("bends on obstacles");
    let follow = || {
        let mut stacks = ContactStacks::new(state.anchor());
        let mut f = stacks.start(&space, &contacts, state.end());
        for &p in &candidate[1..] {
            f = f.and_then(|g| stacks.follow(&space, &g, black_box(p)));
        }
        f.map(|g| g.wrap())
    };
    assert!(follow().is_some(), "the contacts are followed through every move");
    c.bench_function("contacts followed through 64 moves", |b| b.iter(follow));
    c.bench_function("search tether extended by 64 moves, read once", |b| {
        b.iter(|| {
            let mut t = state.for_search();
            t.extend(black_box(&candidate[1..])).expect("free");
            t.reading().wrap
        })
    });
    c.bench_function("triangulate dense2d free space", |b| b.iter(|| FreeSpace::new(black_box(&scene)).expect("ok")));
}

criterion_group! {
    name = topo;
    config = Criterion::default().sample_size(50).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = benches
}
criterion_main!(topo);
