//! Network timing: forward at B = 50 and 70 (the sampler's [`InferenceUnet`], the same on the
//! fast convolutions (Winograd + direct), and candle's [`TemporalUnet::forward`]), and one training step (forward + backward) at B = 128, on the CPU
//! with the machine's threads. `cargo bench -p tmpd-diffusion --bench network`

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use std::time::Instant;
use tmpd_diffusion::model::InferenceUnet;
use tmpd_diffusion::{TemporalUnet, UnetConfig};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn min(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::INFINITY, f64::min)
}

fn main() -> candle_core::Result<()> {
    let dev = Device::Cpu;
    let map = VarMap::new();
    let net = TemporalUnet::new(&UnetConfig::default(), VarBuilder::from_varmap(&map, DType::F32, &dev))?;
    tmpd_diffusion::train::init_weights(&map, 0)?;
    let sampler = InferenceUnet::new(&net)?;
    let fast = InferenceUnet::new(&net)?.with_fast_kernels();
    for b in [50usize, 70] {
        let x = Tensor::randn(0f32, 1.0, (b, 64, 2), &dev)?;
        let xs = x.flatten_all()?.to_vec1::<f32>()?;
        let t = Tensor::from_vec(vec![5u32; b], b, &dev)?;
        let time = |f: &dyn Fn()| -> Vec<f64> {
            (0..32)
                .map(|_| {
                    let t0 = Instant::now();
                    f();
                    t0.elapsed().as_secs_f64()
                })
                .skip(2)
                .collect()
        };
        let ours = time(&|| drop(sampler.forward(&xs, b, 5)));
        let ours_fast = time(&|| drop(fast.forward(&xs, b, 5)));
        let candle = time(&|| drop(net.forward(&x, &t)));
        println!(
            "forward B={b}: sampler (InferenceUnet) median {:.1} ms, min {:.1} ms; on the fast convolutions median {:.1} ms, min {:.1} ms; candle graph median {:.1} ms, min {:.1} ms",
            median(ours.clone()) * 1e3,
            min(&ours) * 1e3,
            median(ours_fast.clone()) * 1e3,
            min(&ours_fast) * 1e3,
            median(candle.clone()) * 1e3,
            min(&candle) * 1e3
        );
    }
    let x = Tensor::randn(0f32, 1.0, (128, 64, 2), &dev)?;
    let t = Tensor::from_vec((0..128u32).map(|i| i % 25).collect(), 128, &dev)?;
    let times: Vec<f64> = (0..12)
        .map(|_| {
            let t0 = Instant::now();
            let loss = net.forward(&x, &t).and_then(|y| y.sqr()?.mean_all());
            let _ = loss.and_then(|l| l.backward());
            t0.elapsed().as_secs_f64()
        })
        .collect();
    let t = &times[1..];
    println!(
        "train step B=128 (forward + backward): median {:.1} ms, min {:.1} ms",
        median(t.to_vec()) * 1e3,
        min(t) * 1e3
    );
    Ok(())
}
