//! Where a TMPD step's time goes (issue 17): on Table I's queries (anchor → first goal of seed-0
//! trials, the tuning seed), the median time of one guided batch (`sample`), of the network
//! evaluations it makes alone (the same batch size, called as often), and of the whole plan call
//! (sampling, repair, retries, back-end). The guidance and repair are the batch minus the network.
//!
//! `VARIANT='{"denoise_steps": 6, "final_evaluations": 0}' cargo run --release -p tmpd-bench
//! --example step_profile -- [QUERIES]` — the variant patches TMPD's `SamplerConfig`; prints one
//! JSON line.
#![allow(clippy::unwrap_used)]

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;
use std::time::Instant;
use tmpd_bench::LifelongConfig;
use tmpd_bench::lifelong::make_trial;
use tmpd_diffusion::{Denoiser, DiffusionModel, SampleRequest, SamplerConfig, TmpdConfig, TmpdPlanner, sample};
use tmpd_plan::{PlanRequest, Planner, StopCondition};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let n: usize = std::env::args().nth(1).map_or(30, |a| a.parse().unwrap());
    let mut v = serde_json::to_value(SamplerConfig::tmpd()).unwrap();
    let patch: serde_json::Value =
        serde_json::from_str(&std::env::var("VARIANT").unwrap_or_else(|_| "{}".into())).unwrap();
    for (k, x) in patch.as_object().unwrap() {
        v[k] = x.clone();
    }
    let sampler: SamplerConfig = serde_json::from_value(v).unwrap();
    let model = Arc::new(DiffusionModel::shipped().unwrap());
    let evaluations = sampler.evaluations(&model.schedule);
    let cfg = LifelongConfig::default();
    let mut planner =
        TmpdPlanner::with_config(model.clone(), TmpdConfig { sampler: sampler.clone(), ..TmpdConfig::default() });
    let (mut batch, mut network, mut plan, mut batches) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let h = model.horizon();
    for i in 0..n {
        let (scene, anchor, goals) = make_trial(&cfg, 0, i).unwrap();
        let req = SampleRequest { scene: &scene, robot_radius: 0.05, start: anchor, goal: goals[0], starts: &[] };
        let t = Instant::now();
        sample(&*model, &model.schedule, model.normalizer(), &req, &sampler, &mut ChaCha8Rng::seed_from_u64(i as u64))
            .unwrap();
        batch.push(t.elapsed().as_secs_f64());
        let x = vec![0.1f32; sampler.samples * h * 2];
        let t = Instant::now();
        for k in 0..evaluations {
            model.predict_noise(&x, sampler.samples, k % model.schedule.len()).unwrap();
        }
        network.push(t.elapsed().as_secs_f64());
        let preq = PlanRequest { scene: &scene, robot_radius: 0.05, start: anchor, goal: goals[0], tether: None };
        let t = Instant::now();
        let out = planner.plan(&preq, &StopCondition::time(30.0), &mut ChaCha8Rng::seed_from_u64(i as u64));
        plan.push(t.elapsed().as_secs_f64());
        batches.push(out.map_or(0, |o| o.stats.batches.unwrap_or(0)) as f64);
    }
    let (b, nw) = (median(batch.clone()), median(network));
    println!(
        "{}",
        serde_json::json!({
            "queries": n,
            "evaluations": evaluations,
            "batch_median_s": b,
            "network_median_s": nw,
            "guidance_and_repair_s": b - nw,
            "plan_median_s": median(plan),
            "batches_mean": batches.iter().sum::<f64>() / n as f64,
            "variant": patch,
        })
    );
}
