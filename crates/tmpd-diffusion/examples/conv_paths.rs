//! The two algorithms of a stride-1 "same" convolution (kernel 5) on the U-Net's layer shapes,
//! forward and forward + backward, best of 40: `cargo run --release -p tmpd-diffusion --example conv_paths`.

use candle_core::{DType, Device, Result, Tensor, Var};
use std::time::Instant;
use tmpd_diffusion::kernels::{self, ConvGeom, ConvPath};

fn best_ms(f: &dyn Fn() -> Result<()>) -> Result<f64> {
    f()?;
    let mut best = f64::INFINITY;
    for _ in 0..40 {
        let t0 = Instant::now();
        f()?;
        best = best.min(t0.elapsed().as_secs_f64() * 1e3);
    }
    Ok(best)
}

fn main() -> Result<()> {
    let dev = Device::Cpu;
    for b in [70usize, 128] {
        for (c, l) in [(32usize, 64usize), (64, 32), (128, 16), (256, 16)] {
            let x = Var::from_tensor(&Tensor::randn(0f32, 1.0, (c, b, l), &dev)?)?;
            let w = Var::from_tensor(&Tensor::randn(0f32, 1.0, (c.min(128), c, 5), &dev)?)?;
            let bias = Tensor::zeros(c.min(128), DType::F32, &dev)?;
            let geom = ConvGeom::new(1, 2);
            let mut row = format!("B={b:<4} C={c:<4} L={l:<3}");
            for path in [ConvPath::Im2col, ConvPath::Shifted, ConvPath::Direct, ConvPath::Winograd] {
                kernels::force_conv_path(path);
                let fwd = best_ms(&|| kernels::conv1d(&x, &w, &bias, geom).map(|_| ()))?;
                let both = best_ms(&|| kernels::conv1d(&x, &w, &bias, geom)?.sum_all()?.backward().map(|_| ()))?;
                row += &format!(" | {path:?}: forward {fwd:.2} ms, + backward {both:.2} ms");
            }
            println!("{row}");
        }
    }
    Ok(())
}
