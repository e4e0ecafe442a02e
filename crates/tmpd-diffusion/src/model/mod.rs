//! The temporal U-Net of MPD (reference README, "Model and diffusion"): base width 32,
//! dim_mults (1, 2, 4), two residual temporal blocks per level, GroupNorm(8), Mish, a sinusoidal
//! time embedding; ε-prediction on `[B, H, d]` trajectories. Built with `new(cfg, vb)`, run with
//! `forward`; weight names follow the fields (`downs.0.0.blocks.0.block.0.weight`, ...).

mod blocks;
mod inference;

pub use blocks::{Conv1dBlock, ResidualTemporalBlock, Upsample1d, conv, mish, sinusoidal_embedding};
pub use inference::InferenceUnet;

use crate::DiffusionError;
use candle_core::{Module, Result, Tensor};
use candle_nn::{Conv1d, Linear, VarBuilder};
use serde::{Deserialize, Serialize};

/// The longest horizon a configuration may ask for (its error message spells it out): far above
/// any trajectory the planners use, and low enough that a corrupt `model.json` cannot make the
/// sampler allocate without bound.
const MAX_HORIZON: usize = 1 << 16;

/// Network shape.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct UnetConfig {
    /// State dimension d (2: positions).
    pub state_dim: usize,
    /// Waypoints H.
    pub horizon: usize,
    /// Base channel width.
    pub base_dim: usize,
    /// Channel multipliers per level.
    pub dim_mults: Vec<usize>,
    /// Time-embedding width.
    pub time_dim: usize,
    /// Convolution kernel size.
    pub kernel_size: usize,
    /// GroupNorm groups.
    pub groups: usize,
}

impl Default for UnetConfig {
    fn default() -> Self {
        Self {
            state_dim: 2,
            horizon: 64,
            base_dim: 32,
            dim_mults: vec![1, 2, 4],
            time_dim: 32,
            kernel_size: 5,
            groups: 8,
        }
    }
}

impl UnetConfig {
    /// Checks that the network can be built and run: two-dimensional states, one positive
    /// multiplier per level, GroupNorm groups dividing every level's width, an odd ("same")
    /// kernel, an even time embedding of two or more frequencies, and a horizon that every level
    /// but the last can halve.
    pub fn validate(&self) -> std::result::Result<(), DiffusionError> {
        if self.state_dim != 2 {
            return Err(DiffusionError::invalid("state_dim", self.state_dim, "trajectories are of 2-D positions"));
        }
        if self.dim_mults.is_empty() || self.dim_mults.contains(&0) {
            return Err(DiffusionError::invalid("dim_mults", &self.dim_mults, "one positive multiplier per level"));
        }
        if self.base_dim == 0 {
            return Err(DiffusionError::invalid("base_dim", self.base_dim, "at least one channel"));
        }
        let widths: Option<Vec<usize>> = self.dim_mults.iter().map(|m| m.checked_mul(self.base_dim)).collect();
        let divides = |w: &usize| self.groups > 0 && w.is_multiple_of(self.groups);
        if !widths.is_some_and(|w| w.iter().all(divides)) || !divides(&self.base_dim) {
            return Err(DiffusionError::invalid("groups", self.groups, "must divide base_dim and every level's width"));
        }
        // Each level but the last halves the trajectory, and the upsampling doubles it again.
        let halvings = u32::try_from(self.dim_mults.len() - 1).ok().and_then(|n| 1usize.checked_shl(n));
        if self.horizon < 2 || self.horizon > MAX_HORIZON || halvings.is_none_or(|f| !self.horizon.is_multiple_of(f)) {
            return Err(DiffusionError::invalid(
                "horizon",
                self.horizon,
                "2 (start and goal) to 65536 waypoints, a multiple of 2^(levels − 1)",
            ));
        }
        if self.kernel_size.is_multiple_of(2) {
            return Err(DiffusionError::invalid(
                "kernel_size",
                self.kernel_size,
                "odd, so that a padded convolution keeps the length",
            ));
        }
        if self.time_dim < 4 || !self.time_dim.is_multiple_of(2) {
            return Err(DiffusionError::invalid(
                "time_dim",
                self.time_dim,
                "even and at least 4 (sines and cosines of ≥ 2 frequencies)",
            ));
        }
        Ok(())
    }
}

struct Level {
    res: [ResidualTemporalBlock; 2],
    down: Option<Conv1d>,
}

struct UpLevel {
    res: [ResidualTemporalBlock; 2],
    up: Option<Upsample1d>,
}

/// The temporal U-Net.
pub struct TemporalUnet {
    cfg: UnetConfig,
    time_mlp: [Linear; 2],
    downs: Vec<Level>,
    mid: [ResidualTemporalBlock; 2],
    ups: Vec<UpLevel>,
    final_block: Conv1dBlock,
    final_conv: Conv1d,
}

impl TemporalUnet {
    /// Builds the network; its variables come from `vb`. A configuration that
    /// [`UnetConfig::validate`] refuses is an error.
    pub fn new(cfg: &UnetConfig, vb: VarBuilder) -> Result<Self> {
        cfg.validate().map_err(candle_core::Error::wrap)?;
        let (k, g, e) = (cfg.kernel_size, cfg.groups, cfg.time_dim);
        let mut dims = vec![cfg.state_dim];
        dims.extend(cfg.dim_mults.iter().map(|m| m * cfg.base_dim));
        let in_out: Vec<(usize, usize)> = dims.windows(2).map(|w| (w[0], w[1])).collect();
        let n = in_out.len();
        let time_mlp =
            [candle_nn::linear(e, e * 4, vb.pp("time_mlp.1"))?, candle_nn::linear(e * 4, e, vb.pp("time_mlp.3"))?];
        let mut downs = Vec::new();
        for (i, &(din, dout)) in in_out.iter().enumerate() {
            let v = vb.pp(format!("downs.{i}"));
            downs.push(Level {
                res: [
                    ResidualTemporalBlock::new(din, dout, e, k, g, v.pp("0"))?,
                    ResidualTemporalBlock::new(dout, dout, e, k, g, v.pp("1"))?,
                ],
                down: if i + 1 < n { Some(blocks::downsample1d(dout, v.pp("2"))?) } else { None },
            });
        }
        let mid_dim = *dims.last().unwrap_or(&cfg.base_dim);
        let mid = [
            ResidualTemporalBlock::new(mid_dim, mid_dim, e, k, g, vb.pp("mid_block1"))?,
            ResidualTemporalBlock::new(mid_dim, mid_dim, e, k, g, vb.pp("mid_block2"))?,
        ];
        let mut ups = Vec::new();
        for (i, &(din, dout)) in in_out[1..].iter().rev().enumerate() {
            let v = vb.pp(format!("ups.{i}"));
            ups.push(UpLevel {
                res: [
                    ResidualTemporalBlock::new(dout * 2, din, e, k, g, v.pp("0"))?,
                    ResidualTemporalBlock::new(din, din, e, k, g, v.pp("1"))?,
                ],
                up: Some(Upsample1d::new(din, v.pp("2"))?),
            });
        }
        let final_block = Conv1dBlock::new(cfg.base_dim, cfg.base_dim, k, g, vb.pp("final_conv.0"))?;
        let final_conv = candle_nn::conv1d(cfg.base_dim, cfg.state_dim, 1, Default::default(), vb.pp("final_conv.1"))?;
        Ok(Self { cfg: cfg.clone(), time_mlp, downs, mid, ups, final_block, final_conv })
    }

    /// The configuration.
    pub fn config(&self) -> &UnetConfig {
        &self.cfg
    }

    /// ε̂ for `x` `[B, H, d]` at steps `t` `[B]` (u32 or f32); returns `[B, H, d]`.
    pub fn forward(&self, x: &Tensor, t: &Tensor) -> Result<Tensor> {
        // Channel-major [d, B, H] inside (see `kernels`).
        let mut x = x.permute((2, 0, 1))?.contiguous()?;
        let temb = sinusoidal_embedding(t, self.cfg.time_dim)?;
        let temb = self.time_mlp[1].forward(&mish(&self.time_mlp[0].forward(&temb)?)?)?;
        let mut skips = Vec::new();
        for level in &self.downs {
            x = level.res[0].forward(&x, &temb)?;
            x = level.res[1].forward(&x, &temb)?;
            skips.push(x.clone());
            if let Some(d) = &level.down {
                x = conv(d, &x)?;
            }
        }
        x = self.mid[0].forward(&x, &temb)?;
        x = self.mid[1].forward(&x, &temb)?;
        for level in &self.ups {
            let skip = skips.pop().ok_or_else(|| candle_core::Error::Msg("U-Net skip missing".into()))?;
            x = Tensor::cat(&[&x, &skip], 0)?;
            x = level.res[0].forward(&x, &temb)?;
            x = level.res[1].forward(&x, &temb)?;
            if let Some(u) = &level.up {
                x = u.forward(&x)?;
            }
        }
        let y = conv(&self.final_conv, &self.final_block.forward(&x)?)?;
        y.permute((1, 2, 0))?.contiguous()
    }
}
