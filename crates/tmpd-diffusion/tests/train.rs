//! A tiny end-to-end run: train a small network on a few trajectories, save, load, sample;
//! checkpoints resume to the same weights; bad model files are clear errors.
#![allow(clippy::unwrap_used)]

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tmpd_diffusion::train::{TrainConfig, TrainData, Trainer};
use tmpd_diffusion::{
    DiffusionModel, ModelConfig, Normalizer, SampleRequest, SamplerConfig, ScheduleConfig, UnetConfig, sample,
};
use tmpd_geom::{Bounds, Scene, Vec2};

fn tiny() -> (UnetConfig, TrainData) {
    let unet = UnetConfig { horizon: 64, base_dim: 8, ..UnetConfig::default() };
    // Two families of arcs between fixed ends, 8 contexts.
    let mut x = Vec::new();
    let mut context = Vec::new();
    for c in 0..8i64 {
        for k in 0..4 {
            let bulge = if k % 2 == 0 { 0.5 } else { -0.5 } * (1.0 + 0.05 * c as f32);
            for i in 0..64 {
                let s = i as f32 / 63.0;
                x.extend([-0.8 + 1.6 * s, bulge * (std::f32::consts::PI * s).sin()]);
            }
            context.push(c);
        }
    }
    (unet, TrainData { x, horizon: 16, context })
}

fn cfg() -> TrainConfig {
    TrainConfig {
        steps: 120,
        batch: 8,
        lr: 2e-3,
        eval_every: 40,
        val_fraction: 0.25,
        seed: 3,
        ..TrainConfig::default()
    }
}

#[test]
fn train_save_load_and_sample() {
    let (unet, data) = tiny();
    let mut tr = Trainer::new(&unet, &cfg(), data).unwrap();
    assert_eq!(tr.split_sizes(), (24, 8));
    let mut losses = Vec::new();
    while !tr.should_stop() {
        losses.push(tr.train_step().unwrap());
        if tr.step % 40 == 0 {
            let v = tr.validate().unwrap();
            assert!(v.is_finite());
            tr.record_validation(v);
        }
    }
    assert_eq!(tr.step, 120);
    let (first, last) = (losses[..20].iter().sum::<f32>() / 20.0, losses[100..].iter().sum::<f32>() / 20.0);
    assert!(last < 0.9 * first, "the loss goes down: {first} → {last}");
    let weights = tr.ema_safetensors().unwrap();
    let config = ModelConfig {
        unet: unet.clone(),
        schedule: ScheduleConfig::default(),
        normalizer: Normalizer { min: [-1.0, -1.0], max: [1.0, 1.0] },
        training: serde_json::json!({"steps": 120}),
    };
    let json = serde_json::to_string(&config).unwrap();
    let model = DiffusionModel::from_bytes(&weights, &json).unwrap();
    let scene = Scene::new(Bounds::square(1.0), vec![]);
    let req = SampleRequest {
        scene: &scene,
        robot_radius: 0.05,
        start: Vec2::new(-0.8, 0.0),
        goal: Vec2::new(0.8, 0.0),
        starts: &[],
    };
    let cfg = SamplerConfig { samples: 4, ..SamplerConfig::mpd() };
    let out =
        sample(&model, &model.schedule, model.normalizer(), &req, &cfg, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    assert_eq!(out.len(), 4);
    assert!(
        out.iter().all(|t| t.len() == 64 && t[0] == req.start && t[63] == req.goal && t.iter().all(|p| p.is_finite()))
    );

    // Bad files.
    assert!(DiffusionModel::from_bytes(b"garbage", &json).is_err());
    assert!(DiffusionModel::from_bytes(&weights, "{").is_err());
    let wrong = serde_json::to_string(&ModelConfig { unet: UnetConfig { base_dim: 16, ..unet }, ..config }).unwrap();
    let e = DiffusionModel::from_bytes(&weights, &wrong).err().unwrap().to_string();
    assert!(e.contains("do not match"), "{e}");
}

#[test]
fn a_resumed_run_equals_an_uninterrupted_one() {
    let (unet, data) = tiny();
    let mut a = Trainer::new(&unet, &cfg(), data.clone()).unwrap();
    for _ in 0..6 {
        a.train_step().unwrap();
    }
    let mut b = Trainer::new(&unet, &cfg(), data.clone()).unwrap();
    for _ in 0..3 {
        b.train_step().unwrap();
    }
    let (ckpt, state) = (b.checkpoint_safetensors().unwrap(), b.state());
    drop(b);
    let mut c = Trainer::new(&unet, &cfg(), data).unwrap();
    c.restore(&ckpt, &state).unwrap();
    for _ in 0..3 {
        c.train_step().unwrap();
    }
    assert_eq!(c.step, 6);
    assert!(a.ema_safetensors().unwrap() == c.ema_safetensors().unwrap(), "same weights after resuming");
}

#[test]
fn training_gives_the_same_weights_on_any_number_of_threads() {
    let (unet, data) = tiny();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut t = Trainer::new(&unet, &cfg(), data.clone()).unwrap();
            for _ in 0..3 {
                t.train_step().unwrap();
            }
            t.ema_safetensors().unwrap()
        })
    };
    assert!(run(1) == run(3), "the batch split and the kernels do not depend on the thread count");
}
