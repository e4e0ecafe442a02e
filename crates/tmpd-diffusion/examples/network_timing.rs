//! Times our network the way `bench/peers/torch_unet.py` times PyTorch's, and prints one JSON line:
//!
//! - forward at B = 50 and 70 through [`InferenceUnet`], the network as `DiffusionModel` runs it
//!   for sampling (no autograd, like `torch.no_grad()`); and, for comparison, through candle's
//!   graph (`TemporalUnet::forward` on the weights as plain tensors);
//! - the training step at B = 128: `Trainer::train_step` (noising with inpainting, forward, loss,
//!   backward, gradient-norm clip, Adam, EMA update);
//! - forward + backward alone at B = 128 (what the `network` bench calls a training step).
//!
//! Medians after warm-up, on `RAYON_NUM_THREADS` threads (2 when unset):
//! `CANDLE_NUM_THREADS=1 cargo run --release -p tmpd-diffusion --example network_timing [-- --forward-runs 30
//! --train-runs 11]` (one candle thread, as the `tmpd` binary sets it).

use candle_core::{DType, Device, Result, Tensor};
use candle_nn::{VarBuilder, VarMap};
use std::time::Instant;
use tmpd_diffusion::model::InferenceUnet;
use tmpd_diffusion::train::{TrainConfig, TrainData, Trainer, init_weights};
use tmpd_diffusion::{TemporalUnet, UnetConfig};

/// Median wall time of `runs` calls of `f` after `warmup` untimed ones, in ms.
fn median_ms(warmup: usize, runs: usize, mut f: impl FnMut() -> Result<()>) -> Result<f64> {
    for _ in 0..warmup {
        f()?;
    }
    let mut times = Vec::with_capacity(runs);
    for _ in 0..runs.max(1) {
        let t0 = Instant::now();
        f()?;
        times.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    Ok(times[times.len() / 2])
}

/// The value after `--name` on the command line, or `default`.
fn arg(name: &str, default: usize) -> usize {
    let args: Vec<String> = std::env::args().collect();
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn main() -> Result<()> {
    let threads = std::env::var("RAYON_NUM_THREADS").ok().and_then(|v| v.parse().ok()).unwrap_or(2usize);
    rayon::ThreadPoolBuilder::new().num_threads(threads).build_global().map_err(candle_core::Error::wrap)?;
    let (forward_runs, train_runs) = (arg("--forward-runs", 30), arg("--train-runs", 11));
    let dev = Device::Cpu;
    let cfg = UnetConfig::default();

    // The training step, on random normalised trajectories (no validation split).
    let (n, h) = (256usize, cfg.horizon);
    let x: Vec<f32> = Tensor::rand(-1f32, 1.0, n * h * 2, &dev)?.to_vec1()?;
    let data = TrainData { x, horizon: h, context: (0..n as i64).map(|i| i / 8).collect() };
    let train_cfg = TrainConfig { batch: 128, val_fraction: 0.0, ..Default::default() };
    let mut trainer = Trainer::new(&cfg, &train_cfg, data).map_err(candle_core::Error::wrap)?;
    let train_b128_ms =
        median_ms(2, train_runs, || trainer.train_step().map(|_| ()).map_err(candle_core::Error::wrap))?;

    // Forward: the trainer's weights loaded the way the sampler loads a model file.
    let vb = VarBuilder::from_buffered_safetensors(
        trainer.ema_safetensors().map_err(candle_core::Error::wrap)?,
        DType::F32,
        &dev,
    )?;
    let net = TemporalUnet::new(&cfg, vb)?;
    let fast = InferenceUnet::new(&net)?;
    let (mut forward_ms, mut candle_forward_ms) = (Vec::new(), Vec::new());
    for b in [50usize, 70] {
        let x = Tensor::randn(0f32, 1.0, (b, h, 2), &dev)?;
        let xs = x.flatten_all()?.to_vec1::<f32>()?;
        let t = Tensor::from_vec(vec![5u32; b], b, &dev)?;
        forward_ms.push(median_ms(3, forward_runs, || fast.forward(&xs, b, 5).map(|_| ()))?);
        candle_forward_ms.push(median_ms(3, forward_runs, || net.forward(&x, &t).map(|_| ()))?);
    }

    // Forward + backward alone, as in `benches/network.rs`.
    let map = VarMap::new();
    let net = TemporalUnet::new(&cfg, VarBuilder::from_varmap(&map, DType::F32, &dev))?;
    init_weights(&map, 0)?;
    let params: usize = map.all_vars().iter().map(|v| v.elem_count()).sum();
    let x = Tensor::randn(0f32, 1.0, (128, h, 2), &dev)?;
    let t = Tensor::from_vec((0..128u32).map(|i| i % 25).collect(), 128, &dev)?;
    let fwd_bwd_b128_ms = median_ms(2, train_runs, || net.forward(&x, &t)?.sqr()?.mean_all()?.backward().map(|_| ()))?;

    let out = serde_json::json!({
        "threads": threads,
        "params": params,
        "forward_runs": forward_runs,
        "train_runs": train_runs,
        "forward_b50_ms": forward_ms[0],
        "forward_b70_ms": forward_ms[1],
        "candle_forward_b50_ms": candle_forward_ms[0],
        "candle_forward_b70_ms": candle_forward_ms[1],
        "train_b128_ms": train_b128_ms,
        "fwd_bwd_b128_ms": fwd_bwd_b128_ms,
    });
    println!("{out}");
    Ok(())
}
