//! The U-Net's forward pass for sampling, on plain slices: the same layers and the same kernels
//! ([`crate::kernels`]) as [`TemporalUnet::forward`], without candle's tensors around them. The
//! sampler calls the network 30–35 times per plan, and candle's per-op work there (a fresh
//! zeroed tensor per op, copies for concatenation and broadcasts, separate passes for the bias,
//! time-embedding and residual adds) cost about as much as the convolutions. Here each
//! convolution writes into a buffer that already holds its bias or residual, GroupNorm + Mish adds
//! the time embedding or accumulates onto the residual in the same pass, and buffers are reused
//! between calls. One diffusion step `t` for the whole batch, as the sampler uses it, so the time
//! embedding is one vector. Tested against [`TemporalUnet::forward`] (`tests/model.rs`).

use super::{Conv1dBlock, ResidualTemporalBlock, TemporalUnet, UnetConfig, sinusoidal_embedding};
use crate::kernels::{
    ConvDims, ConvGeom, Epilogue, NormDims, PackedKernel, conv1d_into, group_norm_mish_into, mish_f32,
    without_fast_kernels,
};
use candle_core::{Result, Tensor};
use rayon::prelude::*;
use std::sync::Mutex;

fn values(t: &Tensor) -> Result<Vec<f32>> {
    t.flatten_all()?.to_vec1::<f32>()
}

/// A linear layer on one vector.
struct Dense {
    w: Vec<f32>,
    b: Vec<f32>,
    inp: usize,
}

impl Dense {
    fn new(layer: &candle_nn::Linear) -> Result<Self> {
        let (out, inp) = layer.weight().dims2()?;
        let b = layer.bias().map(values).transpose()?.unwrap_or_else(|| vec![0.0; out]);
        Ok(Self { w: values(layer.weight())?, b, inp })
    }

    fn apply(&self, x: &[f32]) -> Vec<f32> {
        self.b
            .iter()
            .enumerate()
            .map(|(o, &b)| b + self.w[o * self.inp..][..self.inp].iter().zip(x).map(|(w, x)| w * x).sum::<f32>())
            .collect()
    }
}

/// A convolution: kernel `[cout, cin, k]` (and, once the fast kernels run it, as they lay it
/// out), bias, geometry.
struct Conv {
    w: Vec<f32>,
    packed: PackedKernel,
    b: Vec<f32>,
    cin: usize,
    cout: usize,
    k: usize,
    geom: ConvGeom,
}

impl Conv {
    fn new(layer: &candle_nn::Conv1d) -> Result<Self> {
        let cfg = layer.config();
        let Some(bias) = layer.bias() else { candle_core::bail!("conv1d without bias") };
        Self::from_parts(layer.weight(), bias, ConvGeom::new(cfg.stride, cfg.padding))
    }

    fn from_parts(w: &Tensor, b: &Tensor, geom: ConvGeom) -> Result<Self> {
        let (cout, cin, k) = w.dims3()?;
        Ok(Self { w: values(w)?, packed: PackedKernel::default(), b: values(b)?, cin, cout, k, geom })
    }

    fn dims(&self, b: usize, l: usize) -> ConvDims {
        ConvDims::of(self.cin, b, l, self.cout, self.k, &self.geom)
    }

    /// `y = bias + conv(x)` for `x [cin, b, l]`; returns the output length.
    fn apply(&self, x: &[f32], b: usize, l: usize, y: &mut Vec<f32>) -> usize {
        let d = self.dims(b, l);
        let lout = self.geom.out_len(l, self.k);
        y.clear();
        for &v in &self.b {
            y.extend(std::iter::repeat_n(v, b * lout));
        }
        conv1d_into(x, &self.w, Some(&self.packed), y, d, &self.geom);
        lout
    }
}

/// Conv → GroupNorm → Mish.
struct Block {
    conv: Conv,
    gamma: Vec<f32>,
    beta: Vec<f32>,
    groups: usize,
}

impl Block {
    fn new(block: &Conv1dBlock) -> Result<Self> {
        Ok(Self {
            conv: Conv::new(&block.conv)?,
            gamma: values(&block.gamma)?,
            beta: values(&block.beta)?,
            groups: block.groups,
        })
    }

    /// `out (epi)= mish(norm(conv(x)))`, with `pre` as scratch for the convolution.
    fn apply(
        &self,
        x: &[f32],
        b: usize,
        l: usize,
        pre: &mut Vec<f32>,
        out: &mut Vec<f32>,
        epi: Epilogue,
    ) -> Result<()> {
        let l = self.conv.apply(x, b, l, pre);
        if !matches!(epi, Epilogue::Accumulate) {
            out.resize(pre.len(), 0.0);
        }
        let d = NormDims::of(self.conv.cout, b, l, self.groups)?;
        group_norm_mish_into(pre, out, &self.gamma, &self.beta, d, 1e-5, epi);
        Ok(())
    }
}

/// Two blocks, the time embedding added after the first, and the residual.
struct Res {
    blocks: [Block; 2],
    time: Dense,
    residual: Option<Conv>,
}

impl Res {
    fn new(r: &ResidualTemporalBlock) -> Result<Self> {
        Ok(Self {
            blocks: [Block::new(&r.blocks[0])?, Block::new(&r.blocks[1])?],
            time: Dense::new(&r.time_mlp)?,
            residual: r.residual.as_ref().map(Conv::new).transpose()?,
        })
    }

    /// `x [cin, b, l]` → `out [cout, b, l]`; `temb` is `mish(time embedding)`.
    fn apply(&self, x: &[f32], b: usize, l: usize, temb: &[f32], s: &mut Scratch, out: &mut Vec<f32>) -> Result<()> {
        let tc = self.time.apply(temb);
        self.blocks[0].apply(x, b, l, &mut s.pre, &mut s.mid, Epilogue::AddChannel(&tc))?;
        match &self.residual {
            Some(r) => {
                r.apply(x, b, l, out);
            }
            None => {
                out.clear();
                out.extend_from_slice(x);
            }
        }
        self.blocks[1].apply(&s.mid, b, l, &mut s.pre, out, Epilogue::Accumulate)
    }
}

/// Buffers reused between calls.
#[derive(Default)]
struct Scratch {
    pre: Vec<f32>,
    mid: Vec<f32>,
    a: Vec<f32>,
    b: Vec<f32>,
    skips: Vec<Vec<f32>>,
}

/// The temporal U-Net's weights, laid out for [`InferenceUnet::forward`].
pub struct InferenceUnet {
    cfg: UnetConfig,
    time_mlp: [Dense; 2],
    downs: Vec<([Res; 2], Option<Conv>)>,
    mid: [Res; 2],
    ups: Vec<([Res; 2], Conv)>,
    final_block: Block,
    final_conv: Conv,
    scratch: Mutex<Vec<Scratch>>,
    /// Whether the stride-1 convolutions take the fast kernels (see [`Self::with_fast_kernels`]).
    fast: bool,
}

impl InferenceUnet {
    /// The weights of `net`.
    pub fn new(net: &TemporalUnet) -> Result<Self> {
        let res = |r: &[ResidualTemporalBlock; 2]| -> Result<[Res; 2]> { Ok([Res::new(&r[0])?, Res::new(&r[1])?]) };
        let downs = net
            .downs
            .iter()
            .map(|lv| Ok((res(&lv.res)?, lv.down.as_ref().map(Conv::new).transpose()?)))
            .collect::<Result<_>>()?;
        let ups = net
            .ups
            .iter()
            .map(|lv| {
                let Some(up) = &lv.up else { candle_core::bail!("U-Net up level without upsampling") };
                // ConvTranspose1d(k 4, stride 2, padding 1) = conv of the zero-stuffed input with the
                // flipped, transposed kernel, padding 2 (as `Upsample1d::forward`).
                let w = up.weight.transpose(0, 1)?.contiguous()?.flip(&[2])?.contiguous()?;
                Ok((res(&lv.res)?, Conv::from_parts(&w, &up.bias, ConvGeom { stride: 1, padding: 2, in_dilation: 2 })?))
            })
            .collect::<Result<_>>()?;
        Ok(Self {
            cfg: net.cfg.clone(),
            time_mlp: [Dense::new(&net.time_mlp[0])?, Dense::new(&net.time_mlp[1])?],
            downs,
            mid: res(&net.mid)?,
            ups,
            final_block: Block::new(&net.final_block)?,
            final_conv: Conv::new(&net.final_conv)?,
            scratch: Mutex::new(Vec::new()),
            fast: false,
        })
    }

    /// The same network with its stride-1 convolutions on the fast kernels (Winograd's F(4, 5)
    /// for 5 taps, the direct SIMD kernels for the rest): faster where the CPU has them, but
    /// their sums run in another order than the GEMM paths', which changes which samples win a
    /// plan's selection. The sampler keeps the GEMM paths, so that the benchmark records in
    /// `docs/results` regenerate to the bit; training takes the fast kernels (`kernels::conv1d`).
    pub fn with_fast_kernels(mut self) -> Self {
        self.fast = true;
        self
    }

    /// Whether the stride-1 convolutions take the fast kernels ([`Self::with_fast_kernels`]).
    pub fn fast_kernels(&self) -> bool {
        self.fast
    }

    /// ε̂ for `x` (`[batch, H, d]`, row-major) at diffusion step `t`, as `[batch, H, d]`.
    ///
    /// The batch is split into one part per thread, each run through the whole network on its
    /// thread (the samples are independent: GroupNorm normalises each alone): with every layer on
    /// all threads instead, each of the ~300 small parallel GEMMs of a call pays a
    /// synchronisation.
    pub fn forward(&self, x: &[f32], batch: usize, t: usize) -> Result<Vec<f32>> {
        let (h, d) = (self.cfg.horizon, self.cfg.state_dim);
        if x.len() != batch * h * d {
            candle_core::bail!("U-Net input has {} values, not {batch} × {h} × {d}", x.len());
        }
        let temb = self.time_embedding(t)?;
        let parts = rayon::current_num_threads().min(batch).max(1);
        if parts == 1 {
            return self.forward_part_on_kernels(x, batch, &temb);
        }
        let per = batch.div_ceil(parts) * h * d;
        let outs: Vec<Result<Vec<f32>>> = x
            .par_chunks(per)
            .with_min_len(1)
            .map(|c| crate::kernels::serial(|| self.forward_part_on_kernels(c, c.len() / (h * d), &temb)))
            .collect();
        let mut y = Vec::with_capacity(x.len());
        for part in outs {
            y.extend(part?);
        }
        Ok(y)
    }

    /// [`Self::forward_part`] on the GEMM paths or the fast kernels (see
    /// [`Self::with_fast_kernels`]).
    fn forward_part_on_kernels(&self, x: &[f32], batch: usize, temb: &[f32]) -> Result<Vec<f32>> {
        if self.fast {
            self.forward_part(x, batch, temb)
        } else {
            without_fast_kernels(|| self.forward_part(x, batch, temb))
        }
    }

    /// [`Self::forward`] of one part of the batch, on the calling thread's kernels; `temb` is
    /// [`Self::time_embedding`].
    fn forward_part(&self, x: &[f32], batch: usize, temb: &[f32]) -> Result<Vec<f32>> {
        let (h, d) = (self.cfg.horizon, self.cfg.state_dim);
        let mut s = self
            .scratch
            .lock()
            .map_err(|_| candle_core::Error::Msg("U-Net scratch poisoned".into()))?
            .pop()
            .unwrap_or_default();
        // Channel-major [d, B, H].
        s.a.clear();
        s.a.extend((0..d).flat_map(|c| (0..batch * h).map(move |i| x[i * d + c])));
        let mut l = h;
        let mut skips = std::mem::take(&mut s.skips);
        skips.resize_with(self.downs.len(), Vec::new);
        for ((res, down), skip) in self.downs.iter().zip(skips.iter_mut()) {
            let (mut cur, mut next) = (std::mem::take(&mut s.a), std::mem::take(&mut s.b));
            res[0].apply(&cur, batch, l, temb, &mut s, &mut next)?;
            // The level's output is its skip connection.
            res[1].apply(&next, batch, l, temb, &mut s, skip)?;
            match down {
                Some(down) => l = down.apply(skip, batch, l, &mut cur),
                None => {
                    cur.clear();
                    cur.extend_from_slice(skip);
                }
            }
            (s.a, s.b) = (cur, next);
        }
        for res in &self.mid {
            let (cur, mut next) = (std::mem::take(&mut s.a), std::mem::take(&mut s.b));
            res.apply(&cur, batch, l, temb, &mut s, &mut next)?;
            (s.a, s.b) = (next, cur);
        }
        for (i, (res, up)) in self.ups.iter().enumerate() {
            // Concatenating channel-major tensors along the channels is appending.
            let mut cur = std::mem::take(&mut s.a);
            cur.extend_from_slice(&skips[self.downs.len() - 1 - i]);
            let mut next = std::mem::take(&mut s.b);
            res[0].apply(&cur, batch, l, temb, &mut s, &mut next)?;
            res[1].apply(&next, batch, l, temb, &mut s, &mut cur)?;
            l = up.apply(&cur, batch, l, &mut next);
            (s.a, s.b) = (next, cur);
        }
        let (cur, mut next) = (std::mem::take(&mut s.a), std::mem::take(&mut s.b));
        let mut pre = std::mem::take(&mut s.pre);
        self.final_block.apply(&cur, batch, l, &mut pre, &mut next, Epilogue::Set)?;
        self.final_conv.apply(&next, batch, l, &mut pre);
        let y: Vec<f32> =
            (0..batch * h).flat_map(|i| (0..d).map(move |c| (i, c))).map(|(i, c)| pre[c * batch * h + i]).collect();
        (s.a, s.b, s.pre, s.skips) = (cur, next, pre, skips);
        if let Ok(mut pool) = self.scratch.lock() {
            pool.push(s);
        }
        Ok(y)
    }

    /// `mish(time_mlp(sinusoidal(t)))`: what every residual block's time layer reads.
    fn time_embedding(&self, t: usize) -> Result<Vec<f32>> {
        let step = Tensor::new(&[t as u32], &candle_core::Device::Cpu)?;
        let emb = values(&sinusoidal_embedding(&step, self.cfg.time_dim)?)?;
        let hidden: Vec<f32> = self.time_mlp[0].apply(&emb).into_iter().map(mish_f32).collect();
        Ok(self.time_mlp[1].apply(&hidden).into_iter().map(mish_f32).collect())
    }
}
