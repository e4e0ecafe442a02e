//! The network: shapes, parameter count, and the upsampling layer against candle's own
//! transposed convolution.
#![allow(clippy::unwrap_used)]

use candle_core::{DType, Device, Module, Tensor};
use candle_nn::{VarBuilder, VarMap};
use tmpd_diffusion::{Denoiser, DiffusionError, DiffusionModel, TemporalUnet, UnetConfig};

#[test]
fn shapes_and_parameter_count() {
    let map = VarMap::new();
    let vb = VarBuilder::from_varmap(&map, DType::F32, &Device::Cpu);
    let net = TemporalUnet::new(&UnetConfig::default(), vb).unwrap();
    let params: usize = map.all_vars().iter().map(|v| v.elem_count()).sum();
    assert_eq!(params, 996_674, "the reference network's size");
    let x = Tensor::randn(0f32, 1.0, (3, 64, 2), &Device::Cpu).unwrap();
    let t = Tensor::new(&[0u32, 7, 24], &Device::Cpu).unwrap();
    let y = net.forward(&x, &t).unwrap();
    assert_eq!(y.dims(), &[3, 64, 2]);
}

#[test]
fn upsampling_equals_candles_transposed_convolution() {
    let map = VarMap::new();
    let vb = VarBuilder::from_varmap(&map, DType::F32, &Device::Cpu);
    let up = tmpd_diffusion::model::Upsample1d::new(6, vb.pp("u")).unwrap();
    // The network is channel-major inside: [C, B, L].
    let x = Tensor::randn(0f32, 1.0, (2, 6, 16), &Device::Cpu).unwrap();
    let ours = up.forward(&x.transpose(0, 1).unwrap()).unwrap().transpose(0, 1).unwrap();
    let vars = map.data().lock().unwrap();
    let w = vars.get("u.conv.weight").unwrap().as_tensor().clone();
    let b = vars.get("u.conv.bias").unwrap().as_tensor().clone();
    let reference =
        x.conv_transpose1d(&w, 1, 0, 2, 1, 1).unwrap().broadcast_add(&b.reshape((1, 6, 1)).unwrap()).unwrap();
    assert_eq!(ours.dims(), &[2, 6, 32]);
    let diff = (ours - reference).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
    assert!(diff < 1e-5, "{diff}");
}

#[test]
fn the_inference_network_equals_the_candle_network() {
    let map = VarMap::new();
    let vb = VarBuilder::from_varmap(&map, DType::F32, &Device::Cpu);
    let net = TemporalUnet::new(&UnetConfig::default(), vb).unwrap();
    // Random values everywhere, norms included, so that every epilogue matters.
    tmpd_diffusion::train::init_weights(&map, 3).unwrap();
    for var in map.all_vars() {
        let noise = Tensor::randn(0f32, 0.2, var.shape(), &Device::Cpu).unwrap();
        var.set(&(var.as_tensor() + noise).unwrap()).unwrap();
    }
    // The sampler's GEMM paths and the fast kernels (Winograd and direct).
    let gemm = tmpd_diffusion::model::InferenceUnet::new(&net).unwrap();
    let direct = tmpd_diffusion::model::InferenceUnet::new(&net).unwrap().with_fast_kernels();
    for fast in [&gemm, &direct] {
        // Different batch sizes in turn: the reused buffers must not leak between calls.
        for (b, t) in [(5usize, 0u32), (1, 24), (7, 13), (5, 3)] {
            let x = Tensor::randn(0f32, 1.0, (b, 64, 2), &Device::Cpu).unwrap();
            let reference = net.forward(&x, &Tensor::new(vec![t; b], &Device::Cpu).unwrap()).unwrap();
            let reference = reference.flatten_all().unwrap().to_vec1::<f32>().unwrap();
            let ours = fast.forward(&x.flatten_all().unwrap().to_vec1::<f32>().unwrap(), b, t as usize).unwrap();
            assert_eq!(ours.len(), reference.len());
            let scale = reference.iter().fold(0f32, |m, v| m.max(v.abs()));
            let diff = ours.iter().zip(&reference).fold(0f32, |m, (a, r)| m.max((a - r).abs()));
            assert!(scale > 0.1 && diff <= 1e-4 * scale, "B = {b}, t = {t}: max diff {diff} at scale {scale}");
        }
        assert!(fast.forward(&[0.0; 10], 1, 0).is_err(), "a wrong-sized input is an error");
    }
}

#[test]
fn an_unbuildable_network_config_is_an_error_not_a_panic() {
    let bad = UnetConfig { dim_mults: vec![], ..UnetConfig::default() };
    assert!(matches!(bad.validate(), Err(DiffusionError::InvalidConfig { field: "dim_mults", .. })));
    let vb = VarBuilder::from_varmap(&VarMap::new(), DType::F32, &Device::Cpu);
    assert!(TemporalUnet::new(&bad, vb).is_err());
    assert!(UnetConfig::default().validate().is_ok());
    let odd = UnetConfig { kernel_size: 4, ..UnetConfig::default() };
    assert!(matches!(odd.validate(), Err(DiffusionError::InvalidConfig { field: "kernel_size", .. })));
}

/// The shipped model on the fast convolutions predicts the noise the default (GEMM) paths do, to
/// rounding.
#[test]
fn the_fast_kernels_predict_the_same_noise() {
    let gemm = DiffusionModel::shipped().unwrap();
    let fast = DiffusionModel::shipped().unwrap().with_fast_kernels();
    let b = 6;
    let x =
        Tensor::randn(0f32, 1.0, (b, 64, 2), &Device::Cpu).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
    for t in [0, 9, 24] {
        let (e1, e2) = (gemm.predict_noise(&x, b, t).unwrap(), fast.predict_noise(&x, b, t).unwrap());
        let scale = e1.iter().fold(0f32, |m, v| m.max(v.abs()));
        let diff = e1.iter().zip(&e2).fold(0f32, |m, (a, r)| m.max((a - r).abs()));
        assert!(scale > 0.1 && diff <= 1e-4 * scale, "t = {t}: max diff {diff} at scale {scale}");
    }
}
