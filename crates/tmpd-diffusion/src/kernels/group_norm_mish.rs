//! GroupNorm followed by Mish in one pass over the data, forward and backward, on channel-major
//! tensors `[C, B, L]`: one task per group, which owns its channels' rows and parameters.

use super::input_slice;
use candle_core::{CpuStorage, CustomOp3, Layout, Result, Shape, Tensor};
use rayon::prelude::*;

/// `eˣ` for x ≤ 20 to ~2 ulp, branch-free so that loops over it vectorise: 2^(x·log₂e) split into
/// an integer power (built in the exponent bits) and a degree-6 polynomial on [−½, ½].
#[inline]
fn exp(x: f32) -> f32 {
    let t = (x * std::f32::consts::LOG2_E).max(-126.0);
    // Round to nearest with adds only; the rounded value's low mantissa bits hold k.
    const MAGIC: f32 = 12_582_912.0; // 1.5 · 2²³
    let big = t + MAGIC;
    let k = big - MAGIC;
    let f = t - k;
    let p = 1.0
        + f * (std::f32::consts::LN_2
            + f * (0.240_226_5
                + f * (0.055_504_11 + f * (0.009_618_129 + f * (0.001_333_355_8 + f * 0.000_154_035_3)))));
    p * f32::from_bits((big.to_bits().wrapping_sub(MAGIC.to_bits()).wrapping_add(127)) << 23)
}

/// `tanh(softplus z)` from one exponential: with `n = eᶻ`, it is `n(n+2) / (n(n+2)+2)`.
#[inline]
fn tanh_softplus(z: f32) -> (f32, f32) {
    let n = exp(z.min(20.0));
    let w = n * (n + 2.0);
    (w / (w + 2.0), n)
}

/// Mish, `z · tanh(softplus z)` (exactly `z` above 20, where the tanh is 1 in f32).
#[inline]
pub(crate) fn mish(z: f32) -> f32 {
    z * tanh_softplus(z).0
}

/// Mish's derivative, `t + z (1 − t²) σ(z)` with `t = tanh(softplus z)`.
#[inline]
fn mish_grad(z: f32) -> f32 {
    let (t, n) = tanh_softplus(z);
    t + z * (1.0 - t * t) * (n / (1.0 + n))
}

/// `o = mish(x · scale + shift) + add` over a row.
#[inline(always)]
fn forward_row(o: &mut [f32], x: &[f32], scale: f32, shift: f32, add: f32) {
    for (y, &v) in o.iter_mut().zip(x) {
        *y = mish(v * scale + shift) + add;
    }
}

/// `o += mish(x · scale + shift)` over a row.
#[inline(always)]
fn accumulate_row(o: &mut [f32], x: &[f32], scale: f32, shift: f32) {
    for (y, &v) in o.iter_mut().zip(x) {
        *y += mish(v * scale + shift);
    }
}

/// `(Σ (x − shift), Σ (x − shift)²)` over a row, sixteen lanes per sum so that it vectorises.
#[inline(always)]
fn moments_row(x: &[f32], shift: f32) -> (f32, f32) {
    const W: usize = 16;
    let (mut a, mut q) = ([0f32; W], [0f32; W]);
    let full = x.len() / W * W;
    for c in x[..full].chunks_exact(W) {
        for i in 0..W {
            let v = c[i] - shift;
            a[i] += v;
            q[i] += v * v;
        }
    }
    for &v in &x[full..] {
        a[0] += v - shift;
        q[0] += (v - shift) * (v - shift);
    }
    (a.iter().sum(), q.iter().sum())
}

/// First backward pass over a row: `dxhat = dy · mish'(z) · γ` into `o`; returns
/// `(Σ dz·xhat, Σ dz, Σ dxhat, Σ dxhat·xhat)`.
#[inline(always)]
fn backward_row(o: &mut [f32], x: &[f32], dy: &[f32], mean: f32, rstd: f32, gamma: f32, beta: f32) -> [f32; 4] {
    // Sixteen lanes per sum, so that the loop vectorises.
    const W: usize = 16;
    let mut acc = [[0f32; W]; 2];
    let n = o.len().min(x.len()).min(dy.len());
    let full = n / W * W;
    let mut step = |o: &mut f32, v: f32, gy: f32, lane: usize| {
        let xhat = (v - mean) * rstd;
        let dz = gy * mish_grad(xhat * gamma + beta);
        *o = dz * gamma;
        acc[0][lane] += dz * xhat;
        acc[1][lane] += dz;
    };
    for ((oc, xc), gc) in o[..full].chunks_exact_mut(W).zip(x[..full].chunks_exact(W)).zip(dy[..full].chunks_exact(W)) {
        for i in 0..W {
            step(&mut oc[i], xc[i], gc[i], i);
        }
    }
    for i in full..n {
        step(&mut o[i], x[i], dy[i], 0);
    }
    let (sg, sb) = (acc[0].iter().sum::<f32>(), acc[1].iter().sum::<f32>());
    // dxhat = dz · γ, so its sums follow from dz's.
    [sg, sb, sb * gamma, sg * gamma]
}

/// Second backward pass: `dx = rstd · (dxhat − m1 − xhat · m2)`.
#[inline(always)]
fn finish_row(o: &mut [f32], x: &[f32], mean: f32, rstd: f32, m1: f32, m2: f32) {
    for (o, &v) in o.iter_mut().zip(x) {
        let xhat = (v - mean) * rstd;
        *o = rstd * (*o - m1 - xhat * m2);
    }
}

/// The row kernels compiled for AVX-512 / AVX2 as well, picked at run time.
macro_rules! dispatch {
    ($name:ident => $body:ident ($($arg:ident: $ty:ty),*) -> $ret:ty) => {
        #[allow(unsafe_code)]
        fn $name($($arg: $ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,fma")]
                fn wide($($arg: $ty),*) -> $ret {
                    $body($($arg),*)
                }
                #[target_feature(enable = "avx2,fma")]
                fn mid($($arg: $ty),*) -> $ret {
                    $body($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("fma") {
                    // SAFETY: the CPU has the features `wide` was compiled for.
                    return unsafe { wide($($arg),*) };
                }
                if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                    // SAFETY: as above.
                    return unsafe { mid($($arg),*) };
                }
            }
            $body($($arg),*)
        }
    };
}

dispatch!(forward_row_simd => forward_row(o: &mut [f32], x: &[f32], scale: f32, shift: f32, add: f32) -> ());
dispatch!(accumulate_row_simd => accumulate_row(o: &mut [f32], x: &[f32], scale: f32, shift: f32) -> ());
dispatch!(moments_row_simd => moments_row(x: &[f32], shift: f32) -> (f32, f32));
dispatch!(backward_row_simd => backward_row(o: &mut [f32], x: &[f32], dy: &[f32], mean: f32, rstd: f32, gamma: f32, beta: f32) -> [f32; 4]);
dispatch!(finish_row_simd => finish_row(o: &mut [f32], x: &[f32], mean: f32, rstd: f32, m1: f32, m2: f32) -> ());

/// `Σ x` over a row, vectorised (a plain f32 sum is not: its order is fixed).
pub(super) fn row_sum(x: &[f32]) -> f32 {
    moments_row_simd(x, 0.0).0
}

/// What [`forward_into`] does with the destination.
#[derive(Clone, Copy)]
pub(crate) enum Epilogue<'a> {
    /// `out = mish(·)`.
    Set,
    /// `out = mish(·) + add[c]` (the time embedding of a residual block, per channel).
    AddChannel(&'a [f32]),
    /// `out += mish(·)` (`out` holds a residual).
    Accumulate,
}

/// `out (epilogue)= mish(group_norm(x) · γ + β)` on raw `[C, B, L]` slices, one task per group:
/// the forward of [`GroupNormMish`] and of the inference network.
pub(crate) fn forward_into(x: &[f32], out: &mut [f32], gamma: &[f32], beta: &[f32], d: Dims, eps: f64, epi: Epilogue) {
    let block = d.cg * d.b * d.l;
    let groups = out.len() / block.max(1);
    out.par_chunks_mut(block).zip(x.par_chunks(block)).with_min_len(super::min_len(groups)).enumerate().for_each(
        |(g, (o, xs))| {
            for b in 0..d.b {
                let (mean, rstd) = d.stats(xs, b, eps);
                for (j, r) in d.rows(b) {
                    let c = g * d.cg + j;
                    let scale = rstd * gamma[c];
                    let shift = beta[c] - mean * scale;
                    let (o, xr) = (&mut o[r.clone()], &xs[r]);
                    match epi {
                        Epilogue::Set => forward_row_simd(o, xr, scale, shift, 0.0),
                        Epilogue::AddChannel(add) => forward_row_simd(o, xr, scale, shift, add[c]),
                        Epilogue::Accumulate => accumulate_row_simd(o, xr, scale, shift),
                    }
                }
            }
        },
    );
}

#[derive(Clone, Copy)]
pub(crate) struct Dims {
    c: usize,
    b: usize,
    l: usize,
    /// Channels per group.
    cg: usize,
}

impl Dims {
    fn new(x: &Layout, groups: usize) -> Result<Self> {
        let (c, b, l) = x.shape().dims3()?;
        Self::of(c, b, l, groups)
    }

    /// `[C, B, L]` in `groups` groups.
    pub(crate) fn of(c: usize, b: usize, l: usize, groups: usize) -> Result<Self> {
        if groups == 0 || !c.is_multiple_of(groups) {
            candle_core::bail!("group norm: {groups} groups do not divide {c} channels");
        }
        Ok(Self { c, b, l, cg: c / groups })
    }

    /// The rows of sample `b` in a group's block `[cg, B, L]`.
    fn rows(&self, b: usize) -> impl Iterator<Item = (usize, std::ops::Range<usize>)> + '_ {
        (0..self.cg).map(move |j| (j, (j * self.b + b) * self.l..(j * self.b + b + 1) * self.l))
    }

    /// Mean and 1/√(var + eps) of sample `b` in a group's block (per-row f32 sums of the
    /// deviations from the group's first value, which vectorise, combined in f64).
    fn stats(&self, block: &[f32], b: usize, eps: f64) -> (f32, f32) {
        let (mut s1, mut s2) = (0f64, 0f64);
        let shift = block[self.rows(b).next().map_or(0, |(_, r)| r.start)];
        for (_, r) in self.rows(b) {
            let (a, q) = moments_row_simd(&block[r], shift);
            s1 += a as f64;
            s2 += q as f64;
        }
        let m = (self.cg * self.l) as f64;
        let mean = s1 / m;
        let var = (s2 / m - mean * mean).max(0.0);
        ((mean + shift as f64) as f32, (1.0 / (var + eps).sqrt()) as f32)
    }
}

/// `mish(group_norm(x [C, B, L]) · γ + β)`.
pub(super) struct GroupNormMish {
    pub groups: usize,
    pub eps: f64,
}

impl CustomOp3 for GroupNormMish {
    fn name(&self) -> &'static str {
        "tmpd-group-norm-mish"
    }

    fn cpu_fwd(
        &self,
        sx: &CpuStorage,
        lx: &Layout,
        sg: &CpuStorage,
        lg: &Layout,
        sb: &CpuStorage,
        lb: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let d = Dims::new(lx, self.groups)?;
        let (x, gamma, beta) = (input_slice(sx, lx)?, input_slice(sg, lg)?, input_slice(sb, lb)?);
        let mut out = vec![0f32; x.len()];
        forward_into(x, &mut out, gamma, beta, d, self.eps, Epilogue::Set);
        Ok((CpuStorage::F32(out), Shape::from((d.c, d.b, d.l))))
    }

    fn bwd(
        &self,
        x: &Tensor,
        gamma: &Tensor,
        beta: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let gb = Tensor::cat(&[gamma, beta], 0)?;
        let back = GroupNormMishBackward { groups: self.groups, eps: self.eps };
        let packed = x.apply_op3_no_bwd(&gb, &grad.contiguous()?, &back)?;
        let (nx, c) = (x.elem_count(), gamma.elem_count());
        let dx = packed.narrow(0, 0, nx)?.reshape(x.shape())?;
        let dgamma = packed.narrow(0, nx, c)?;
        let dbeta = packed.narrow(0, nx + c, c)?;
        Ok((Some(dx), Some(dgamma), Some(dbeta)))
    }
}

/// `(x, [γ | β], dy) → [dx | dγ | dβ]` flattened.
struct GroupNormMishBackward {
    groups: usize,
    eps: f64,
}

impl CustomOp3 for GroupNormMishBackward {
    fn name(&self) -> &'static str {
        "tmpd-group-norm-mish-backward"
    }

    fn cpu_fwd(
        &self,
        sx: &CpuStorage,
        lx: &Layout,
        sgb: &CpuStorage,
        lgb: &Layout,
        sdy: &CpuStorage,
        ldy: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let d = Dims::new(lx, self.groups)?;
        let (x, gb, dy) = (input_slice(sx, lx)?, input_slice(sgb, lgb)?, input_slice(sdy, ldy)?);
        let (gamma, beta) = gb.split_at(d.c);
        let block = d.cg * d.b * d.l;
        let mut out = vec![0f32; x.len() + 2 * d.c];
        let (dx, dparams) = out.split_at_mut(x.len());
        let (dgamma, dbeta) = dparams.split_at_mut(d.c);
        dx.par_chunks_mut(block)
            .zip(x.par_chunks(block).zip(dy.par_chunks(block)))
            .zip(dgamma.par_chunks_mut(d.cg).zip(dbeta.par_chunks_mut(d.cg)))
            .with_min_len(super::min_len(self.groups))
            .enumerate()
            .for_each(|(g, ((dxs, (xs, dys)), (dg, dbt)))| {
                for b in 0..d.b {
                    let (mean, rstd) = d.stats(xs, b, self.eps);
                    let (mut s1, mut s2) = (0f64, 0f64);
                    // First pass: dz = dy · mish'(z), dxhat = dz · γ into dx, and the sums.
                    for (j, r) in d.rows(b) {
                        let c = g * d.cg + j;
                        let (o, x, gy) = (&mut dxs[r.clone()], &xs[r.clone()], &dys[r]);
                        let acc = backward_row_simd(o, x, gy, mean, rstd, gamma[c], beta[c]);
                        dg[j] += acc[0];
                        dbt[j] += acc[1];
                        s1 += acc[2] as f64;
                        s2 += acc[3] as f64;
                    }
                    // Second pass: dx = rstd · (dxhat − mean(dxhat) − xhat · mean(dxhat · xhat)).
                    let m = (d.cg * d.l) as f64;
                    let (m1, m2) = ((s1 / m) as f32, (s2 / m) as f32);
                    for (_, r) in d.rows(b) {
                        finish_row_simd(&mut dxs[r.clone()], &xs[r], mean, rstd, m1, m2);
                    }
                }
            });
        let len = out.len();
        Ok((CpuStorage::F32(out), Shape::from(len)))
    }
}
