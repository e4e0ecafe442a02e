//! tmp
use rand::SeedableRng;
use std::sync::Arc;
use tmpd_bench::render::{Layer, render_to_file};
use tmpd_bench::{LifelongConfig, lifelong};
use tmpd_diffusion::{DiffusionModel, SampleRequest, SamplerConfig, sample};
fn main() -> anyhow::Result<()> {
    let w = std::fs::read("runs/default/model.safetensors")?;
    let j = std::fs::read_to_string("runs/default/model.json")?;
    let model = Arc::new(DiffusionModel::from_bytes(&w, &j)?);
    let cfg = LifelongConfig::default();
    let mode = std::env::args().nth(1).unwrap_or("tmpd".into());
    let (scene, anchor, goals) = lifelong::make_trial(&cfg, 1, 0)?;
    let mut scfg = if mode == "mpd" {
        SamplerConfig::mpd()
    } else if mode == "plain" {
        SamplerConfig { guide_fraction: 0.0, noise_scale: 1.0, final_steps: 0, ..SamplerConfig::tmpd() }
    } else {
        SamplerConfig::tmpd()
    };
    if let Ok(w) = std::env::var("SW") {
        scfg.costs.smoothness_weight = w.parse()?;
    }
    let base = tmpd_geom::Scene {
        obstacles: scene.obstacles.iter().filter(|o| o.fixed != Some(false)).cloned().collect(),
        ..scene.clone()
    };
    let sc = if std::env::args().nth(2).is_some() { &base } else { &scene };
    let req = SampleRequest { scene: sc, robot_radius: 0.05, start: anchor, goal: goals[0] };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let s = sample(&*model, &model.schedule, model.normalizer(), &req, &scfg, &mut rng)?;
    let mut clear: Vec<f64> = s
        .iter()
        .map(|t| t.windows(2).map(|w| sc.segment_sdf(w[0], w[1], 0.05).0).fold(f64::INFINITY, f64::min))
        .collect();
    clear.sort_by(f64::total_cmp);
    println!(
        "min clearance per sample (sorted): {:?}",
        &clear.iter().map(|c| (c * 1000.0).round() / 1000.0).collect::<Vec<_>>()
    );
    println!("first sample: {:?}", &s[0][..4]);
    render_to_file(
        sc,
        vec![Layer::Candidates { paths: s.clone() }, Layer::Path { points: s[0].clone(), color: 1 }],
        std::path::Path::new("/tmp/samples.png"),
    )?;
    Ok(())
}
