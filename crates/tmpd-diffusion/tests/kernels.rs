//! The fast CPU kernels against candle's own ops (values and gradients) and finite differences.
#![allow(clippy::unwrap_used, missing_docs)]

use candle_core::{DType, Device, Result, Tensor, Var};
use candle_nn::{VarBuilder, VarMap};
use tmpd_diffusion::kernels::{self, ConvGeom, ConvPath};
use tmpd_diffusion::{TemporalUnet, UnetConfig};

fn randn(shape: &[usize], seed: u64) -> Tensor {
    // Deterministic pseudo-random values (candle's randn is not seedable on the CPU).
    let n: usize = shape.iter().product();
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let v: Vec<f32> = (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            ((s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) as f32
        })
        .collect();
    Tensor::from_vec(v, shape, &Device::Cpu).unwrap()
}

fn max_diff(a: &Tensor, b: &Tensor) -> f32 {
    (a - b).unwrap().abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap()
}

/// `f(args)` and the gradients of `Σ f(args) · r` for each argument.
fn value_and_grads(args: &[Tensor], f: &dyn Fn(&[Tensor]) -> Result<Tensor>) -> (Tensor, Vec<Tensor>) {
    let vars: Vec<Var> = args.iter().map(|a| Var::from_tensor(a).unwrap()).collect();
    let ts: Vec<Tensor> = vars.iter().map(|v| v.as_tensor().clone()).collect();
    let y = f(&ts).unwrap();
    let r = randn(y.dims(), 99);
    let grads = (&y * &r).unwrap().sum_all().unwrap().backward().unwrap();
    (y, ts.iter().map(|t| grads.get(t).unwrap().clone()).collect())
}

/// Values, and the gradients of the arguments listed in `grads`, agree.
fn agree(
    args: &[Tensor],
    fast: &dyn Fn(&[Tensor]) -> Result<Tensor>,
    reference: &dyn Fn(&[Tensor]) -> Result<Tensor>,
    grads: &[usize],
) {
    let (y1, g1) = value_and_grads(args, fast);
    let (y2, g2) = value_and_grads(args, reference);
    assert_eq!(y1.dims(), y2.dims());
    assert!(max_diff(&y1, &y2) < 1e-5, "values differ by {}", max_diff(&y1, &y2));
    for &i in grads {
        assert!(max_diff(&g1[i], &g2[i]) < 1e-4, "gradient {i} differs by {}", max_diff(&g1[i], &g2[i]));
    }
}

/// Central differences of `Σ f(args) · r` at a few coordinates of every argument.
fn finite_differences(args: &[Tensor], f: &dyn Fn(&[Tensor]) -> Result<Tensor>) {
    let (y, grads) = value_and_grads(args, f);
    let r = randn(y.dims(), 99);
    let loss = |a: &[Tensor]| (f(a).unwrap() * &r).unwrap().sum_all().unwrap().to_scalar::<f32>().unwrap() as f64;
    for (i, g) in grads.iter().enumerate() {
        let g: Vec<f32> = g.flatten_all().unwrap().to_vec1().unwrap();
        let n = g.len();
        for j in [0, n / 3, n / 2, n - 1] {
            let eps = 1e-2f32;
            let bump = |s: f32| {
                let mut v: Vec<f32> = args[i].flatten_all().unwrap().to_vec1().unwrap();
                v[j] += s;
                let mut a = args.to_vec();
                a[i] = Tensor::from_vec(v, args[i].dims(), &Device::Cpu).unwrap();
                loss(&a)
            };
            let numeric = (bump(eps) - bump(-eps)) / (2.0 * eps as f64);
            let tol = 2e-2 * (1.0 + numeric.abs());
            assert!((numeric - g[j] as f64).abs() < tol, "arg {i}[{j}]: numeric {numeric}, analytic {}", g[j]);
        }
    }
}

const GEOMS: [(usize, ConvGeom); 5] = [
    (5, ConvGeom { stride: 1, padding: 2, in_dilation: 1 }),
    (3, ConvGeom { stride: 2, padding: 1, in_dilation: 1 }),
    (1, ConvGeom { stride: 1, padding: 0, in_dilation: 1 }),
    (4, ConvGeom { stride: 1, padding: 2, in_dilation: 2 }),
    (3, ConvGeom { stride: 2, padding: 0, in_dilation: 2 }),
];

#[test]
fn conv1d_matches_candle_in_values_and_gradients() {
    for path in [ConvPath::Im2col, ConvPath::Shifted] {
        kernels::force_conv_path(path);
        conv1d_matches_candle();
    }
}

fn conv1d_matches_candle() {
    for (i, &(k, geom)) in GEOMS.iter().enumerate() {
        for l in [3, 8, 9] {
            let args = [randn(&[5, 3, l], i as u64), randn(&[4, 5, k], 10 + i as u64), randn(&[4], 20 + i as u64)];
            agree(
                &args,
                &|a| kernels::conv1d(&a[0], &a[1], &a[2], geom),
                &|a| kernels::conv1d_reference(&a[0], &a[1], &a[2], geom),
                &[0, 1, 2],
            );
        }
    }
}

/// The direct kernels and Winograd's F(4, 5) for 5 taps (AVX-512 and AVX2, lengths a multiple
/// of 16; elsewhere the same call runs the GEMM paths): every tap count, partial tiles of outputs
/// (3, 9) and positions (B·L not a multiple of 96; groups of Winograd tiles cut short), and a
/// single input channel, on all threads and on one.
#[test]
fn conv1d_direct_matches_candle_in_values_and_gradients() {
    for path in [ConvPath::Direct, ConvPath::DirectAvx2, ConvPath::Winograd, ConvPath::WinogradAvx2] {
        kernels::force_conv_path(path);
        conv1d_direct_matches_candle();
    }
    kernels::force_conv_path(ConvPath::Auto);
}

fn conv1d_direct_matches_candle() {
    for (case, &(b, cin, cout, l)) in [(1, 2, 4, 16), (3, 5, 9, 32), (7, 1, 3, 48), (2, 6, 8, 64)].iter().enumerate() {
        for k in [1, 3, 5, 7] {
            let geom = ConvGeom::new(1, (k - 1) / 2);
            let seed = (10 * case + k) as u64;
            let args = [randn(&[cin, b, l], seed), randn(&[cout, cin, k], 100 + seed), randn(&[cout], 200 + seed)];
            let fast = |a: &[Tensor]| kernels::conv1d(&a[0], &a[1], &a[2], geom);
            let reference = |a: &[Tensor]| kernels::conv1d_reference(&a[0], &a[1], &a[2], geom);
            agree(&args, &fast, &reference, &[0, 1, 2]);
            kernels::serial(|| agree(&args, &fast, &reference, &[0, 1, 2]));
        }
    }
}

/// The direct and Winograd kernels past their blocks: inputs beyond one block of 64, positions
/// beyond a panel (384; Winograd's: 84 tiles) and a kernel-gradient block (1024), ten output
/// tiles over the threads; and the same values and gradients to the bit on one thread and on all.
#[test]
fn conv1d_direct_blocks_match_candle_and_do_not_depend_on_the_threads() {
    let (b, cin, cout, l, k) = (20, 70, 40, 64, 5);
    let geom = ConvGeom::new(1, 2);
    let args = [(randn(&[cin, b, l], 1) * 0.2).unwrap(), (randn(&[cout, cin, k], 2) * 0.2).unwrap(), randn(&[cout], 3)];
    let fast = |a: &[Tensor]| kernels::conv1d(&a[0], &a[1], &a[2], geom);
    let reference = |a: &[Tensor]| kernels::conv1d_reference(&a[0], &a[1], &a[2], geom);
    let flat = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    for path in [ConvPath::Direct, ConvPath::DirectAvx2, ConvPath::Winograd, ConvPath::WinogradAvx2] {
        kernels::force_conv_path(path);
        agree(&args, &fast, &reference, &[0, 1, 2]);
        let (y1, g1) = value_and_grads(&args, &fast);
        let (y2, g2) = kernels::serial(|| value_and_grads(&args, &fast));
        assert_eq!(flat(&y1), flat(&y2), "{path:?}: values on one thread and on all");
        for (a, b) in g1.iter().zip(&g2) {
            assert_eq!(flat(a), flat(b), "{path:?}: gradients on one thread and on all");
        }
    }
    kernels::force_conv_path(ConvPath::Auto);
}

#[test]
fn conv1d_gradients_match_finite_differences() {
    for path in [ConvPath::Im2col, ConvPath::Shifted] {
        kernels::force_conv_path(path);
        for (i, &(k, geom)) in GEOMS.iter().enumerate() {
            let args = [randn(&[3, 2, 7], 30 + i as u64), randn(&[4, 3, k], 40 + i as u64), randn(&[4], 50)];
            finite_differences(&args, &|a| kernels::conv1d(&a[0], &a[1], &a[2], geom));
        }
    }
}

/// Why the reference is not `Tensor::conv1d`: candle 0.11's own conv1d backward disagrees with
/// finite differences (kernel gradient). If a candle upgrade fixes it, this test fails and the
/// reference can go back to `Tensor::conv1d`.
#[test]
fn candle_conv1d_kernel_gradient_is_wrong() {
    let args = [randn(&[3, 5, 8], 0), randn(&[4, 5, 5], 10)];
    let zero = Tensor::zeros(4, DType::F32, &Device::Cpu).unwrap();
    let ours = |a: &[Tensor]| kernels::conv1d(&a[0].transpose(0, 1)?, &a[1], &zero, GEOMS[0].1)?.transpose(0, 1);
    let (_, ours) = value_and_grads(&args, &ours);
    let (_, candle) = value_and_grads(&args, &|a| a[0].conv1d(&a[1], 2, 1, 1, 1));
    assert!(max_diff(&ours[0], &candle[0]) < 1e-4, "the input gradients agree");
    assert!(max_diff(&ours[1], &candle[1]) > 0.1, "the kernel gradients do not");
}

#[test]
fn group_norm_mish_matches_candle_and_finite_differences() {
    for (c, groups, l) in [(8, 4, 6), (16, 8, 5), (6, 1, 3)] {
        let x = (randn(&[c, 3, l], c as u64) * 3.0).unwrap();
        let gamma = (randn(&[c], 7) + 1.0).unwrap();
        let beta = randn(&[c], 8);
        let args = [x, gamma, beta];
        agree(
            &args,
            &|a| kernels::group_norm_mish(&a[0], &a[1], &a[2], groups, 1e-5),
            &|a| kernels::group_norm_mish_reference(&a[0], &a[1], &a[2], groups, 1e-5),
            &[0, 1, 2],
        );
        finite_differences(&args, &|a| kernels::group_norm_mish(&a[0], &a[1], &a[2], groups, 1e-5));
    }
}

#[test]
fn the_network_is_the_same_with_the_fast_kernels_and_its_gradients_match_finite_differences() {
    let map = VarMap::new();
    let net =
        TemporalUnet::new(&UnetConfig::default(), VarBuilder::from_varmap(&map, DType::F32, &Device::Cpu)).unwrap();
    let x = randn(&[4, 64, 2], 5);
    let t = Tensor::from_vec(vec![0u32, 3, 11, 24], 4, &Device::Cpu).unwrap();
    let loss = || net.forward(&x, &t).unwrap().sqr().unwrap().sum_all().unwrap();
    let data = map.data().lock().unwrap();
    let vars: Vec<Var> = data.values().cloned().collect();
    kernels::use_reference_ops(true);
    let (reference, reference_grads) = (loss(), loss().backward().unwrap());
    kernels::use_reference_ops(false);
    let (value, grads) = (loss(), loss().backward().unwrap());
    let rel = (value.to_scalar::<f32>().unwrap() / reference.to_scalar::<f32>().unwrap() - 1.0).abs();
    assert!(rel < 1e-5, "losses differ by {rel}");
    for v in &vars {
        let (a, b) = (grads.get(v.as_tensor()).unwrap(), reference_grads.get(v.as_tensor()).unwrap());
        let scale = b.abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap().max(1e-3);
        assert!(max_diff(a, b) / scale < 1e-3, "gradient differs by {} (scale {scale})", max_diff(a, b));
    }
    let mut names: Vec<&String> = data.keys().collect();
    names.sort();
    for name in names.iter().filter(|n| n.contains("weight")).step_by(7) {
        let var = &data[*name];
        let g: Vec<f32> = grads.get(var.as_tensor()).unwrap().flatten_all().unwrap().to_vec1().unwrap();
        let j = g.iter().enumerate().max_by(|a, b| a.1.abs().total_cmp(&b.1.abs())).unwrap().0;
        let original = var.as_tensor().copy().unwrap();
        let bump = |s: f32| {
            let mut v: Vec<f32> = original.flatten_all().unwrap().to_vec1().unwrap();
            v[j] += s;
            var.set(&Tensor::from_vec(v, original.dims(), &Device::Cpu).unwrap()).unwrap();
            loss().to_scalar::<f32>().unwrap() as f64
        };
        let eps = 1e-2;
        let numeric = (bump(eps) - bump(-eps)) / (2.0 * eps as f64);
        var.set(&original).unwrap();
        assert!(
            (numeric - g[j] as f64).abs() < 3e-2 * (1.0 + numeric.abs()),
            "{name}[{j}]: numeric {numeric}, analytic {}",
            g[j]
        );
    }
}
