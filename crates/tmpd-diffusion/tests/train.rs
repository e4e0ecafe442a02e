//! A tiny end-to-end run: train a small network on a few trajectories, save, load, sample;
//! checkpoints resume to the same weights; bad data, configs, model files and checkpoints are
//! typed errors, not panics.
#![allow(clippy::unwrap_used)]

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tmpd_diffusion::train::{TrainConfig, TrainData, Trainer};
use tmpd_diffusion::{
    DiffusionError, DiffusionModel, ModelConfig, Normalizer, SampleRequest, SamplerConfig, ScheduleConfig, UnetConfig,
    sample,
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
    (unet, TrainData { x, horizon: 64, context })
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
        if tr.step.is_multiple_of(40) {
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
    assert!(matches!(DiffusionModel::from_bytes(b"garbage", &json), Err(DiffusionError::Safetensors(_))));
    assert!(matches!(DiffusionModel::from_bytes(&weights, "{"), Err(DiffusionError::ModelJson(_))));
    let wrong = serde_json::to_string(&ModelConfig { unet: UnetConfig { base_dim: 16, ..unet }, ..config }).unwrap();
    assert!(matches!(DiffusionModel::from_bytes(&weights, &wrong), Err(DiffusionError::TensorShape { .. })));
}

/// The tiny network's untrained weights and a `model.json` that fits them.
fn tiny_model_files() -> (Vec<u8>, ModelConfig) {
    let (unet, data) = tiny();
    let weights = Trainer::new(&unet, &cfg(), data).unwrap().ema_safetensors().unwrap();
    let config = ModelConfig {
        unet,
        schedule: ScheduleConfig::default(),
        normalizer: Normalizer { min: [-1.0, -1.0], max: [1.0, 1.0] },
        training: serde_json::Value::Null,
    };
    (weights, config)
}

#[test]
fn a_model_file_missing_a_tensor_names_it() {
    let (weights, config) = tiny_model_files();
    let st = safetensors::SafeTensors::deserialize(&weights).unwrap();
    let kept: Vec<_> = st.tensors().into_iter().filter(|(n, _)| n != "final_conv.1.weight").collect();
    let cut = safetensors::serialize(kept, None).unwrap();
    let json = serde_json::to_string(&config).unwrap();
    assert!(DiffusionModel::from_bytes(&weights, &json).is_ok());
    match DiffusionModel::from_bytes(&cut, &json) {
        Err(DiffusionError::MissingTensor { name }) => assert_eq!(name, "final_conv.1.weight"),
        other => panic!("{:?}", other.err()),
    }
}

#[test]
fn a_model_file_with_a_misshapen_tensor_names_it() {
    let (weights, config) = tiny_model_files();
    let json =
        serde_json::to_string(&ModelConfig { unet: UnetConfig { time_dim: 16, ..config.unet.clone() }, ..config })
            .unwrap();
    match DiffusionModel::from_bytes(&weights, &json) {
        Err(DiffusionError::TensorShape { name, expected, found }) => {
            assert!(name.starts_with("downs.") || name.starts_with("mid") || name.starts_with("time_mlp"), "{name}");
            assert_ne!(expected, found);
        }
        other => panic!("{:?}", other.err()),
    }
}

#[test]
fn a_model_config_that_cannot_run_is_an_error_not_a_panic() {
    let (weights, config) = tiny_model_files();
    let unet = config.unet.clone();
    let cases = [
        ("dim_mults", ModelConfig { unet: UnetConfig { dim_mults: vec![], ..unet.clone() }, ..config.clone() }),
        ("groups", ModelConfig { unet: UnetConfig { groups: 0, ..unet.clone() }, ..config.clone() }),
        ("horizon", ModelConfig { unet: UnetConfig { horizon: 63, ..unet.clone() }, ..config.clone() }),
        ("time_dim", ModelConfig { unet: UnetConfig { time_dim: 2, ..unet.clone() }, ..config.clone() }),
        ("steps", ModelConfig { schedule: ScheduleConfig { steps: 0, ..ScheduleConfig::default() }, ..config.clone() }),
        ("normalizer", ModelConfig { normalizer: Normalizer { min: [0.0, 0.0], max: [1.0, 0.0] }, ..config.clone() }),
    ];
    for (field, bad) in cases {
        let json = serde_json::to_string(&bad).unwrap();
        match DiffusionModel::from_bytes(&weights, &json) {
            Err(DiffusionError::InvalidConfig { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {:?}", other.err()),
        }
    }
}

#[test]
fn trainer_refuses_data_of_another_horizon() {
    let (unet, mut data) = tiny();
    data.horizon = 16;
    data.x.truncate(data.len() * 16 * 2);
    assert!(matches!(Trainer::new(&unet, &cfg(), data), Err(DiffusionError::HorizonMismatch { model: 64, data: 16 })));
}

#[test]
fn a_horizon_below_two_is_an_error_not_a_panic() {
    // One level, so that no halving limits the horizon: only `h − 2` of the loss would.
    let unet = UnetConfig { horizon: 1, base_dim: 8, dim_mults: vec![1], ..UnetConfig::default() };
    let data = TrainData { x: vec![0.0; 8 * 2], horizon: 1, context: (0..8).collect() };
    assert!(matches!(Trainer::new(&unet, &cfg(), data), Err(DiffusionError::InvalidConfig { field: "horizon", .. })));
}

#[test]
fn trainer_refuses_empty_data() {
    let (unet, _) = tiny();
    let data = TrainData { x: vec![], horizon: 64, context: vec![] };
    assert!(matches!(Trainer::new(&unet, &cfg(), data), Err(DiffusionError::EmptyData)));
}

#[test]
fn trainer_refuses_non_finite_data() {
    let (unet, mut data) = tiny();
    data.x[2 * 64 * 2 + 5] = f32::NAN;
    assert!(matches!(Trainer::new(&unet, &cfg(), data), Err(DiffusionError::NonFiniteData { trajectory: 2 })));
}

#[test]
fn trainer_refuses_data_that_does_not_fill_its_trajectories() {
    let (unet, mut data) = tiny();
    data.x.pop();
    assert!(matches!(
        Trainer::new(&unet, &cfg(), data),
        Err(DiffusionError::DataShape { values: 4095, trajectories: 32, horizon: 64 })
    ));
}

#[test]
fn a_zero_batch_is_an_error_not_a_panic() {
    let (unet, data) = tiny();
    let zero = TrainConfig { batch: 0, ..cfg() };
    assert!(matches!(Trainer::new(&unet, &zero, data), Err(DiffusionError::InvalidConfig { field: "batch", .. })));
}

#[test]
fn a_bad_checkpoint_is_an_error_and_leaves_the_run_as_it_was() {
    let (unet, data) = tiny();
    let mut tr = Trainer::new(&unet, &cfg(), data).unwrap();
    tr.train_step().unwrap();
    let (before, state) = (tr.ema_safetensors().unwrap(), tr.state());
    let ckpt = tr.checkpoint_safetensors().unwrap();
    assert!(matches!(tr.restore(b"nonsense", &state), Err(DiffusionError::Safetensors(_))));
    // The model file has the weights but not the optimiser's moments.
    let st = safetensors::SafeTensors::deserialize(&ckpt).unwrap();
    let kept: Vec<_> = st.tensors().into_iter().filter(|(n, _)| !n.starts_with("adam_v.")).collect();
    let cut = safetensors::serialize(kept, None).unwrap();
    match tr.restore(&cut, &state) {
        Err(DiffusionError::MissingTensor { name }) => assert!(name.starts_with("adam_v."), "{name}"),
        other => panic!("{other:?}"),
    }
    assert!(matches!(tr.init_from(&ckpt), Err(DiffusionError::MissingTensor { .. })), "a checkpoint is no model");
    assert!(tr.ema_safetensors().unwrap() == before, "nothing was set");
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
