//! Times our network the way `bench/peers/torch_unet.py` times PyTorch's, and prints one JSON line:
//!
//! - forward at B = 50 and 70 through [`InferenceUnet`], the network as `DiffusionModel` runs it
//!   for sampling (no autograd, like `torch.no_grad()`; the GEMM paths); the same with the fast
//!   kernels, Winograd's F(4, 5) and the direct ones (`direct_forward_*`,
//!   [`InferenceUnet::with_fast_kernels`]); and, for comparison,
//!   through candle's graph (`TemporalUnet::forward` on the weights as plain tensors);
//! - the training step at B = 128: `Trainer::train_step` (noising with inpainting, forward, loss,
//!   backward, gradient-norm clip, Adam, EMA update);
//! - forward + backward alone at B = 128 (what the `network` bench calls a training step);
//! - the machine's measured FP32 peak: independent FMA chains in registers on every thread at once,
//!   on the widest vectors the CPU runs, the best of rounds before and after the timings
//!   (`fma_peak_gflops`). The nominal formula (cores × FMA units
//!   × lanes × 2 × clock) overstates CPUs that split 512-bit FMAs into two 256-bit halves (AMD
//!   Zen 4: half the formula's AVX-512 figure).
//!
//! `--gemm` runs the convolutions on the GEMM paths instead of the fast kernels; `--versus-gemm`
//! (or `--versus-direct`: the direct kernels without Winograd; `--avx2`: the fast kernels on AVX2
//! vectors, as an AVX2 machine runs them)
//! adds both, call by call in turn (a before/after in one sitting). Medians after warm-up, on `RAYON_NUM_THREADS` threads (2 when unset):
//! `CANDLE_NUM_THREADS=1 cargo run --release -p tmpd-diffusion --example network_timing [-- --forward-runs 30
//! --train-runs 11]` (one candle thread, as the `tmpd` binary sets it).

use candle_core::{DType, Device, Result, Tensor};
use candle_nn::{VarBuilder, VarMap};
use std::time::Instant;
use tmpd_diffusion::kernels::{self, ConvPath};
use tmpd_diffusion::model::InferenceUnet;
use tmpd_diffusion::train::{TrainConfig, TrainData, Trainer, init_weights};
use tmpd_diffusion::{TemporalUnet, UnetConfig};

/// Makes the convolutions on every thread of the pool (and this one) take `path`.
fn set_conv_path(path: ConvPath) {
    rayon::broadcast(|_| kernels::force_conv_path(path));
    kernels::force_conv_path(path);
}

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
    // `--gemm`: the convolutions on the GEMM paths, as before the direct kernels (on every thread:
    // the choice is per thread).
    // `--avx2`: the fast kernels on 8-lane AVX2 vectors even where AVX-512 is there (what an
    // AVX2 machine runs).
    let gemm = std::env::args().any(|a| a == "--gemm");
    let avx2 = std::env::args().any(|a| a == "--avx2");
    let default_path = match (gemm, avx2) {
        (true, _) => ConvPath::Gemm,
        (false, true) => ConvPath::WinogradAvx2,
        (false, false) => ConvPath::Auto,
    };
    set_conv_path(default_path);
    // The peak before and after the timings (the best of both): this machine's speed drifts.
    let peak_before = fma_peak(threads);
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
    let sampler = InferenceUnet::new(&net)?;
    let fast = InferenceUnet::new(&net)?.with_fast_kernels();
    let (mut forward_ms, mut direct_forward_ms, mut candle_forward_ms) = (Vec::new(), Vec::new(), Vec::new());
    for b in [50usize, 70] {
        let x = Tensor::randn(0f32, 1.0, (b, h, 2), &dev)?;
        let xs = x.flatten_all()?.to_vec1::<f32>()?;
        let t = Tensor::from_vec(vec![5u32; b], b, &dev)?;
        forward_ms.push(median_ms(3, forward_runs, || sampler.forward(&xs, b, 5).map(|_| ()))?);
        direct_forward_ms.push(median_ms(3, forward_runs, || fast.forward(&xs, b, 5).map(|_| ()))?);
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

    // `--versus-gemm` / `--versus-direct`: the forward (B = 70) and the training step on the
    // default paths and on the GEMM paths (or the direct kernels without Winograd), call by call
    // in turn (a drift of the machine's speed then hits both).
    let peer = if std::env::args().any(|a| a == "--versus-gemm") {
        Some(("gemm", ConvPath::Gemm))
    } else if std::env::args().any(|a| a == "--versus-direct") {
        Some(("direct", if avx2 { ConvPath::DirectAvx2 } else { ConvPath::Direct }))
    } else {
        None
    };
    let versus = if let Some((name, path)) = peer {
        let x: Vec<f32> = Tensor::randn(0f32, 1.0, (70, h, 2), &dev)?.flatten_all()?.to_vec1()?;
        let (mut fwd, mut train) = ([Vec::new(), Vec::new()], [Vec::new(), Vec::new()]);
        for run in 0..forward_runs.max(train_runs) + 2 {
            // The network on the fast kernels: a forced path decides which run.
            for (i, path) in [default_path, path].into_iter().enumerate() {
                set_conv_path(path);
                let t0 = Instant::now();
                fast.forward(&x, 70, 5)?;
                fwd[i].push(t0.elapsed().as_secs_f64() * 1e3);
                if run < train_runs + 2 {
                    let t0 = Instant::now();
                    trainer.train_step().map_err(candle_core::Error::wrap)?;
                    train[i].push(t0.elapsed().as_secs_f64() * 1e3);
                }
            }
        }
        set_conv_path(default_path);
        // The first two calls of each are warm-up.
        let med = |v: &mut Vec<f64>| {
            let mut v = v.split_off(2);
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        serde_json::json!({
            "forward_b70_ms": {"default": med(&mut fwd[0]), name: med(&mut fwd[1])},
            "train_b128_ms": {"default": med(&mut train[0]), name: med(&mut train[1])},
        })
    } else {
        serde_json::Value::Null
    };

    let peak_after = fma_peak(threads);
    let (fma_peak_gflops, fma_isa) = if peak_after.0 > peak_before.0 { peak_after } else { peak_before };
    let out = serde_json::json!({
        "fma_peak_gflops": fma_peak_gflops,
        "fma_isa": fma_isa,
        "conv_path": format!("{default_path:?}").to_lowercase(),
        "versus": versus,
        "threads": threads,
        "params": params,
        "forward_runs": forward_runs,
        "train_runs": train_runs,
        "forward_b50_ms": forward_ms[0],
        "forward_b70_ms": forward_ms[1],
        "direct_forward_b50_ms": direct_forward_ms[0],
        "direct_forward_b70_ms": direct_forward_ms[1],
        "candle_forward_b50_ms": candle_forward_ms[0],
        "candle_forward_b70_ms": candle_forward_ms[1],
        "train_b128_ms": train_b128_ms,
        "fwd_bwd_b128_ms": fwd_bwd_b128_ms,
    });
    println!("{out}");
    Ok(())
}

/// FP32 GFLOP/s of 24 independent FMA chains per thread on `threads` threads started together
/// (a barrier), best of five rounds of ~0.2 s; and the instruction set used.
fn fma_peak(threads: usize) -> (f64, &'static str) {
    let iters = 20_000_000usize;
    let mut best = (0f64, "none");
    for _ in 0..5 {
        let barrier = std::sync::Barrier::new(threads);
        let res: Vec<(f64, &'static str, f64)> = std::thread::scope(|s| {
            let handles: Vec<_> = (0..threads)
                .map(|_| {
                    s.spawn(|| {
                        barrier.wait();
                        let t0 = Instant::now();
                        let (flops, isa) = fma_chains(iters);
                        (flops, isa, t0.elapsed().as_secs_f64())
                    })
                })
                .collect();
            handles.into_iter().filter_map(|h| h.join().ok()).collect()
        });
        let secs = res.iter().map(|r| r.2).fold(0f64, f64::max);
        let gflops = res.iter().map(|r| r.0).sum::<f64>() / secs / 1e9;
        if gflops > best.0 {
            best = (gflops, res.first().map_or("none", |r| r.1));
        }
    }
    best
}

/// The flops of `iters` rounds of 24 independent FMAs (and the instruction set used).
#[allow(unsafe_code)]
fn fma_chains(iters: usize) -> (f64, &'static str) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        #[target_feature(enable = "avx512f")]
        fn wide(iters: usize) -> f32 {
            let (m, c) = (_mm512_set1_ps(0.999_999), _mm512_set1_ps(1e-7));
            let mut a = [_mm512_set1_ps(1.0); 24];
            for _ in 0..iters {
                for v in a.iter_mut() {
                    *v = _mm512_fmadd_ps(*v, m, c);
                }
            }
            a.iter().map(|v| _mm512_reduce_add_ps(*v)).sum()
        }
        #[target_feature(enable = "avx2,fma")]
        fn mid(iters: usize) -> f32 {
            let (m, c) = (_mm256_set1_ps(0.999_999), _mm256_set1_ps(1e-7));
            let mut a = [_mm256_set1_ps(1.0); 12];
            for _ in 0..iters {
                for v in a.iter_mut() {
                    *v = _mm256_fmadd_ps(*v, m, c);
                }
            }
            let mut out = [0f32; 8];
            let s = a.iter().fold(_mm256_setzero_ps(), |s, v| _mm256_add_ps(s, *v));
            // SAFETY: `out` holds 8 floats.
            unsafe { _mm256_storeu_ps(out.as_mut_ptr(), s) };
            out.iter().sum()
        }
        // `--avx2`: the peak of the vectors the kernels then run on.
        let narrow = std::env::args().any(|a| a == "--avx2");
        if std::arch::is_x86_feature_detected!("avx512f") && !narrow {
            // SAFETY: the CPU has AVX-512F.
            std::hint::black_box(unsafe { wide(iters) });
            return ((iters * 24 * 16 * 2) as f64, "AVX-512");
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU has AVX2 and FMA.
            std::hint::black_box(unsafe { mid(iters) });
            return ((iters * 12 * 8 * 2) as f64, "AVX2+FMA");
        }
    }
    let mut a = [1f32; 8];
    for _ in 0..iters {
        for v in a.iter_mut() {
            *v = v.mul_add(0.999_999, 1e-7);
        }
    }
    std::hint::black_box(a);
    ((iters * 8 * 2) as f64, "scalar")
}
