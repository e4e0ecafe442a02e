//! Issue 20's lifelong cable check: replays a run's executed steps with a frictional cable and
//! compares, step by step, the capstan equation's prediction `e^{μθ}` (the taut tether's) with the
//! simulated `T_robot / T_base` of the settled cable's pull test (Spearman's ρ over the steps):
//! `cargo run --release -p tmpd-bench --example tension_correlation -- DIR PLANNER MU OUT.json`
//! (e.g. `docs/results/lifelong tmpd 0.3 docs/results/capstan-check/lifelong-tmpd.json`); a fifth
//! argument sets the constraint passes per substep (default `CableConfig::FRICTION_PASSES`).
use rayon::prelude::*;
use tmpd_bench::PlannerKind;
use tmpd_bench::tether::{TetherTrial, simulate_record, summarize};
use tmpd_tether::CableConfig;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (dir, planner, mu, out, passes) = match args.as_slice() {
        [d, p, m, o] => (d, p, m, o, CableConfig::FRICTION_PASSES),
        [d, p, m, o, n] => (d, p, m, o, n.parse()?),
        _ => return Err("usage: tension_correlation DIR PLANNER MU OUT.json [PASSES]".into()),
    };
    let planner: PlannerKind = planner.parse()?;
    let mu: f64 = mu.parse()?;
    let records = tmpd_bench::runner::read_trials(&std::path::Path::new(dir).join("trials.jsonl"))?;
    let mine: Vec<_> = records.into_iter().filter(|r| r.planner == planner).collect();
    let cfg = CableConfig { friction: mu, iterations: passes, ..CableConfig::default() };
    let t0 = std::time::Instant::now();
    let trials: Vec<TetherTrial> = mine.par_iter().map(|r| simulate_record(r, &cfg)).collect::<Result<_, _>>()?;
    let summary = summarize(&trials);
    let pairs: Vec<[f64; 2]> = trials
        .iter()
        .flat_map(|t| &t.steps)
        .filter_map(|s| s.capstan_ratio.zip(s.tension_ratio).map(|(p, m)| [p, m]))
        .collect();
    let report = serde_json::json!({
        "run": dir, "planner": planner, "mu": mu, "cable": cfg, "summary": summary,
        "pairs": pairs, "wall_time_s": t0.elapsed().as_secs_f64(),
    });
    tmpd_io::write_text_atomic(std::path::Path::new(out), &serde_json::to_string_pretty(&report)?)?;
    for (name, s) in &summary {
        println!(
            "{name}: {} steps, Spearman ρ {:?}, agreement {:.1} %, × real time {:.0}",
            s.steps,
            s.tension_spearman,
            100.0 * s.agreement,
            s.real_time_factor_median
        );
    }
    Ok(())
}
