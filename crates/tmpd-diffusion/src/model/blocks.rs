//! The building blocks of the temporal U-Net (Janner et al.'s diffuser, as used by MPD).

use crate::kernels::{self, ConvGeom};
use candle_core::{D, Module, Result, Tensor};
use candle_nn::{Conv1d, Conv1dConfig, Linear, VarBuilder};

/// Mish, `x · tanh(softplus(x))`, with a softplus that cannot overflow.
pub fn mish(x: &Tensor) -> Result<Tensor> {
    let softplus = (x.relu()? + (x.abs()?.neg()?.exp()? + 1.0)?.log()?)?;
    x * softplus.tanh()?
}

/// Sinusoidal embedding of the diffusion step: `[sin(t ω_k), cos(t ω_k)]`, ω_k = 10000^(−k/(h−1)).
pub fn sinusoidal_embedding(t: &Tensor, dim: usize) -> Result<Tensor> {
    let half = dim / 2;
    let scale = (10000f64).ln() / (half as f64 - 1.0);
    let freqs: Vec<f32> = (0..half).map(|k| (-(k as f64) * scale).exp() as f32).collect();
    let freqs = Tensor::from_vec(freqs, (1, half), t.device())?;
    let args = t.to_dtype(candle_core::DType::F32)?.unsqueeze(1)?.broadcast_mul(&freqs)?;
    Tensor::cat(&[args.sin()?, args.cos()?], D::Minus1)
}

/// A candle `Conv1d` layer (its weights and initialisation) run through [`kernels::conv1d`].
pub fn conv(layer: &Conv1d, x: &Tensor) -> Result<Tensor> {
    let cfg = layer.config();
    let w = layer.weight();
    match layer.bias() {
        Some(b) => kernels::conv1d(x, w, b, ConvGeom::new(cfg.stride, cfg.padding)),
        None => candle_core::bail!("conv1d without bias"),
    }
}

/// Conv1d → GroupNorm → Mish.
#[derive(Clone, Debug)]
pub struct Conv1dBlock {
    pub(super) conv: Conv1d,
    pub(super) gamma: Tensor,
    pub(super) beta: Tensor,
    pub(super) groups: usize,
}

impl Conv1dBlock {
    /// `block.0` is the convolution and `block.1` the norm, as in the reference weights.
    pub fn new(inp: usize, out: usize, kernel: usize, groups: usize, vb: VarBuilder) -> Result<Self> {
        let cfg = Conv1dConfig { padding: kernel / 2, ..Default::default() };
        let conv = candle_nn::conv1d(inp, out, kernel, cfg, vb.pp("block.0"))?;
        let gamma = vb.pp("block.1").get_with_hints(out, "weight", candle_nn::Init::Const(1.0))?;
        let beta = vb.pp("block.1").get_with_hints(out, "bias", candle_nn::Init::Const(0.0))?;
        Ok(Self { conv, gamma, beta, groups })
    }
}

impl Module for Conv1dBlock {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        kernels::group_norm_mish(&conv(&self.conv, x)?, &self.gamma, &self.beta, self.groups, 1e-5)
    }
}

/// Two conv blocks with the time embedding added after the first, plus a 1×1 residual.
#[derive(Clone, Debug)]
pub struct ResidualTemporalBlock {
    pub(super) blocks: [Conv1dBlock; 2],
    pub(super) time_mlp: Linear,
    pub(super) residual: Option<Conv1d>,
}

impl ResidualTemporalBlock {
    /// A block from `inp` to `out` channels with a `embed`-dimensional time embedding.
    pub fn new(inp: usize, out: usize, embed: usize, kernel: usize, groups: usize, vb: VarBuilder) -> Result<Self> {
        let blocks = [
            Conv1dBlock::new(inp, out, kernel, groups, vb.pp("blocks.0"))?,
            Conv1dBlock::new(out, out, kernel, groups, vb.pp("blocks.1"))?,
        ];
        let time_mlp = candle_nn::linear(embed, out, vb.pp("time_mlp.1"))?;
        let residual = if inp != out {
            Some(candle_nn::conv1d(inp, out, 1, Default::default(), vb.pp("residual_conv"))?)
        } else {
            None
        };
        Ok(Self { blocks, time_mlp, residual })
    }

    /// `x`: `[C, B, L]` (channel-major, see `kernels`), `t`: `[B, embed]`.
    pub fn forward(&self, x: &Tensor, t: &Tensor) -> Result<Tensor> {
        let temb = self.time_mlp.forward(&mish(t)?)?.t()?.unsqueeze(2)?;
        let h = self.blocks[0].forward(x)?.broadcast_add(&temb)?;
        let h = self.blocks[1].forward(&h)?;
        match &self.residual {
            Some(r) => h + conv(r, x)?,
            None => h + x,
        }
    }
}

/// `ConvTranspose1d(c, c, 4, stride 2, padding 1)` written as a convolution of the zero-stuffed
/// input with the flipped kernel, so that it has a backward pass. Weights keep PyTorch's
/// transposed-convolution layout `[in, out, k]`.
#[derive(Clone, Debug)]
pub struct Upsample1d {
    pub(super) weight: Tensor,
    pub(super) bias: Tensor,
}

impl Upsample1d {
    /// An upsampling layer on `c` channels.
    pub fn new(c: usize, vb: VarBuilder) -> Result<Self> {
        let bound = 1.0 / ((c * 4) as f64).sqrt();
        let init = candle_nn::Init::Uniform { lo: -bound, up: bound };
        Ok(Self {
            weight: vb.get_with_hints((c, c, 4), "conv.weight", init)?,
            bias: vb.get_with_hints(c, "conv.bias", init)?,
        })
    }
}

impl Module for Upsample1d {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        // Transposed conv (k 4, stride 2, padding 1) = conv of the zero-stuffed input, padding 4 − 1 − 1.
        let w = self.weight.transpose(0, 1)?.contiguous()?.flip(&[2])?.contiguous()?;
        kernels::conv1d(x, &w, &self.bias, ConvGeom { stride: 1, padding: 2, in_dilation: 2 })
    }
}

/// `Conv1d(c, c, 3, stride 2, padding 1)`.
pub fn downsample1d(c: usize, vb: VarBuilder) -> Result<Conv1d> {
    candle_nn::conv1d(c, c, 3, Conv1dConfig { padding: 1, stride: 2, ..Default::default() }, vb.pp("conv"))
}
