//! Median planning time per lifelong step for the classical planners (issue targets: Topo-A* and
//! Topo-RRT ≤ 0.2 s), on random benchmark scenes with the paper's trials, one core, each planner at
//! the benchmark's robot radius (the paper's relaxed 0.02 for Topo-A*).
//!
//! `cargo bench -p tmpd-plan --bench lifelong_steps [-- TRIALS]`

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;
use tmpd_diffusion::PlannerKind;
use tmpd_geom::{SceneGenConfig, TrialConfig, base_map, derive_seed, random_scene, sample_trial};
use tmpd_plan::{PlanRequest, StopCondition};
use tmpd_topo::{FreeSpace, TetherState};

fn main() {
    let trials: usize = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(20);
    let base = base_map("dense2d").expect("embedded map");
    for kind in [PlannerKind::TopoVg, PlannerKind::TopoAstar, PlannerKind::TopoRrt, PlannerKind::RrtConnect] {
        let mut planner = kind.build(None, &serde_json::Value::Null).expect("a classical planner");
        let radius = kind.benchmark_robot_radius();
        let (mut times, mut fails, mut tangled) = (Vec::new(), 0, 0);
        for trial in 0..trials as u64 {
            let scene = random_scene(&base, &SceneGenConfig::default(), trial);
            let t = sample_trial(&scene, &TrialConfig::default(), trial).expect("trial");
            let space = Arc::new(FreeSpace::new(&scene).expect("triangulates"));
            let mut tether = TetherState::new(space, t.anchor).expect("free anchor");
            let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(7, trial));
            for &goal in &t.waypoints {
                let req = PlanRequest {
                    scene: &scene,
                    robot_radius: radius,
                    start: tether.end(),
                    goal,
                    tether: Some(&tether),
                };
                match planner.plan(&req, &StopCondition::time(30.0), &mut rng) {
                    Ok(out) => {
                        times.push(out.stats.time_s);
                        tether.extend(&out.path).expect("valid path");
                        tangled += tether.is_tangled(0.95) as usize;
                    }
                    Err(e) => {
                        fails += 1;
                        eprintln!("{} trial {trial}: {e}", planner.name());
                        break;
                    }
                }
            }
        }
        times.sort_by(f64::total_cmp);
        let median = times.get(times.len() / 2).copied().unwrap_or(f64::NAN);
        let mean = times.iter().sum::<f64>() / times.len().max(1) as f64;
        let p90 = times.get(times.len() * 9 / 10).copied().unwrap_or(f64::NAN);
        println!(
            "{:<12} steps {:>4}  median {:.4} s  mean {:.4} s  p90 {:.4} s  failed trials {fails}  tangled steps {tangled}",
            planner.name(),
            times.len(),
            median,
            mean,
            p90
        );
    }
}
