//! How many guided samples are collision-free on unseen benchmark scenes, per sampler variant: the
//! quick diagnostic of a model and a sampler schedule (Table I's queries: anchor → first goal).
//!
//! `VARIANTS='[["mpd", {}], ["final30", {"final_steps": 30}]]' cargo run --release -p tmpd-bench
//! --example sample_quality -- [QUERIES] [MODEL.safetensors]` — each variant patches MPD's
//! `SamplerConfig` (`costs` fields too). `CHECK=r`: the collision radius (0.05); `BASE=1`: sample on
//! the training map itself instead; `DUMP=DIR`: write each query's scene and samples there.
//! Prints the queries without a free sample.
#![allow(clippy::unwrap_used)]

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tmpd_bench::LifelongConfig;
use tmpd_bench::lifelong::make_trial;
use tmpd_diffusion::{DiffusionModel, SampleRequest, SamplerConfig, sample};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map_or(20, |a| a.parse().unwrap());
    let weights = args.get(2).map_or("models/dense2d.safetensors".to_string(), |a| a.clone());
    let config = weights.replace(".safetensors", ".json");
    let model =
        DiffusionModel::from_bytes(&std::fs::read(&weights).unwrap(), &std::fs::read_to_string(&config).unwrap())
            .unwrap();
    let variants: Vec<(&str, SamplerConfig)> = serde_json::from_str::<Vec<(String, serde_json::Value)>>(
        &std::env::var("VARIANTS").unwrap_or_else(|_| r#"[["mpd", {}]]"#.into()),
    )
    .unwrap()
    .into_iter()
    .map(|(name, patch)| {
        let mut v = serde_json::to_value(SamplerConfig::mpd()).unwrap();
        for (k, x) in patch.as_object().unwrap() {
            if let Some(costs) = x.as_object().filter(|_| k == "costs") {
                for (ck, cx) in costs {
                    v["costs"][ck] = cx.clone();
                }
            } else {
                v[k] = x.clone();
            }
        }
        (&*name.leak(), serde_json::from_value(v).unwrap())
    })
    .collect();
    let cfg = LifelongConfig::default();
    for (name, sc) in &variants {
        let (mut free_frac, mut ok, mut time, mut ran) = (0.0, 0, 0.0, 0);
        let mut failed = Vec::new();
        for i in 0..n {
            let (mut scene, anchor, goals) = make_trial(&cfg, 0, i).unwrap();
            if std::env::var("BASE").is_ok() {
                // The training map itself (the start and goal may then lie in a base obstacle the
                // random scene removed: skip those).
                scene = tmpd_geom::base_map("dense2d").unwrap();
                if !scene.point_is_free(anchor, 0.05) || !scene.point_is_free(goals[0], 0.05) {
                    continue;
                }
            }
            ran += 1;
            let req = SampleRequest { scene: &scene, robot_radius: 0.05, start: anchor, goal: goals[0], starts: &[] };
            let mut rng = ChaCha8Rng::seed_from_u64(i as u64);
            let t = std::time::Instant::now();
            let s = sample(&model, &model.schedule, model.normalizer(), &req, sc, &mut rng).unwrap();
            time += t.elapsed().as_secs_f64();
            if let Ok(d) = std::env::var("DUMP") {
                std::fs::write(format!("{d}/scene{i}.json"), scene.to_json_string()).unwrap();
                for (k, tr) in s.iter().enumerate() {
                    std::fs::write(format!("{d}/q{i}_s{k}.json"), tmpd_geom::path_to_json_string(tr)).unwrap();
                }
            }
            let check: f64 = std::env::var("CHECK").map_or(0.05, |c| c.parse().unwrap());
            let free = s.iter().filter(|tr| tr.windows(2).all(|w| scene.segment_is_free(w[0], w[1], check))).count();
            free_frac += free as f64 / s.len() as f64;
            ok += usize::from(free > 0);
            if free == 0 {
                failed.push(i);
            }
        }
        let ran_f = ran.max(1) as f64;
        println!(
            "{name:24} {ran} queries: some sample free {:5.1} %, free samples {:5.1} %, {:.2} s per query",
            100.0 * ok as f64 / ran_f,
            100.0 * free_frac / ran_f,
            time / ran_f
        );
        println!("{:24} no free sample: {failed:?}", "");
    }
}
