//! 1-D convolution as one batched im2col + GEMM over all samples, forward and backward, on
//! channel-major tensors `[C, B, L]`: the GEMM's output rows are then the output channels, so
//! nothing is permuted (see `kernels`).
//!
//! `in_dilation = 2` convolves the zero-stuffed input (`x[i]` at `2i`, zeros between) without
//! materialising the zeros: the upsampling (transposed) convolution.

use super::{Acc, Mat, conv1d_direct, conv1d_winograd, gemm_into, gemm_serial, input_slice, min_len, sum_over_chunks};
use candle_core::{CpuStorage, CustomOp3, Layout, Result, Shape, Tensor};
use rayon::prelude::*;
use std::sync::OnceLock;

/// Which algorithm a stride-1 "same" convolution uses (see [`super::force_conv_path`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConvPath {
    /// Winograd's F(4, 5) where it applies, else the direct kernels where they apply, else a
    /// GEMM path by layer shape.
    Auto,
    /// A GEMM path by layer shape, never the direct kernels (the choice before them).
    Gemm,
    /// im2col + one GEMM.
    Im2col,
    /// K shifted GEMMs with boundary corrections.
    Shifted,
    /// The direct SIMD kernels where they apply (`conv1d_direct`), else by layer shape.
    Direct,
    /// As `Direct`, on 8-lane AVX2 vectors even where AVX-512 is there (for tests).
    DirectAvx2,
    /// As `Auto` (for tests and measurements).
    Winograd,
    /// As `Winograd`, on 8-lane AVX2 vectors even where AVX-512 is there (for tests).
    WinogradAvx2,
}

impl ConvPath {
    /// Whether the path takes Winograd's F(4, 5) where it applies.
    fn winograd(self) -> bool {
        matches!(self, Self::Auto | Self::Winograd | Self::WinogradAvx2)
    }

    /// Whether the path takes the direct kernels where they apply.
    fn direct(self) -> bool {
        self.winograd() || matches!(self, Self::Direct | Self::DirectAvx2)
    }
}

/// Stride, zero padding and input dilation of a convolution.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConvGeom {
    /// Output step in (dilated) input positions.
    pub stride: usize,
    /// Zeros added at both ends of the (dilated) input.
    pub padding: usize,
    /// Spacing of the input samples (1: plain convolution, 2: zero-stuffed input).
    pub in_dilation: usize,
}

impl ConvGeom {
    /// A plain convolution.
    pub fn new(stride: usize, padding: usize) -> Self {
        Self { stride, padding, in_dilation: 1 }
    }

    /// Output length for an input of length `l` and a kernel of size `k`.
    pub fn out_len(&self, l: usize, k: usize) -> usize {
        let dilated = (l - 1) * self.in_dilation + 1 + 2 * self.padding;
        if dilated < k { 0 } else { (dilated - k) / self.stride + 1 }
    }

    /// The outputs that tap `kk` reads from a real input sample: `(first output, output step,
    /// its input index, input step, count)` for `lout` outputs and an input of length `l`.
    fn taps(&self, kk: usize, l: usize, lout: usize) -> (usize, usize, usize, usize, usize) {
        let (s, d, p) = (self.stride, self.in_dilation, self.padding);
        // Output lo reads dilated position e = lo·s + kk − p; real samples at e = i·d, 0 ≤ i < l.
        let Some(first) = (0..lout).find(|&lo| {
            let e = lo * s + kk;
            e >= p && (e - p).is_multiple_of(d) && (e - p) / d < l
        }) else {
            return (0, 1, 0, 1, 0);
        };
        let lo_step = d / gcd(s, d);
        let in_step = s * lo_step / d;
        let i0 = (first * s + kk - p) / d;
        let count = ((lout - first).div_ceil(lo_step)).min((l - i0).div_ceil(in_step));
        (first, lo_step, i0, in_step, count)
    }
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 { a } else { gcd(b, a % b) }
}

#[derive(Clone, Copy, Debug)]
pub(crate) struct Dims {
    pub(super) b: usize,
    pub(super) cin: usize,
    pub(super) l: usize,
    pub(super) cout: usize,
    pub(super) k: usize,
    lout: usize,
}

impl Dims {
    fn new(x: &Layout, w: &Layout, g: &ConvGeom) -> Result<Self> {
        let (cin, b, l) = x.shape().dims3()?;
        let (cout, cin_w, k) = w.shape().dims3()?;
        if cin != cin_w {
            candle_core::bail!("conv1d: input has {cin} channels, the kernel {cin_w}");
        }
        Ok(Self::of(cin, b, l, cout, k, g))
    }

    /// An input `[cin, b, l]` and a kernel `[cout, cin, k]`.
    pub(crate) fn of(cin: usize, b: usize, l: usize, cout: usize, k: usize, g: &ConvGeom) -> Self {
        Self { b, cin, l, cout, k, lout: g.out_len(l, k) }
    }

    /// Output elements `[cout, b, lout]`.
    pub(crate) fn out_len(&self) -> usize {
        self.cout * self.n()
    }

    /// Columns of the im2col matrix (all samples' output positions).
    fn n(&self) -> usize {
        self.b * self.lout
    }

    /// The padding of a stride-1 "same" convolution (output length = input length), which runs
    /// without im2col (see [`shifted`]).
    fn same_padding(&self, g: &ConvGeom) -> Option<usize> {
        // Measured (examples/conv_paths.rs): the shifted GEMMs win on long, narrow layers; on
        // short ones the boundary corrections outweigh the saved im2col.
        let wins = match super::conv_path() {
            ConvPath::Im2col => false,
            ConvPath::Shifted => true,
            _ => self.l >= 32,
        };
        (self.is_same(g) && self.l >= self.k && wins).then_some(g.padding)
    }

    /// The padding of a stride-1 "same" convolution that the direct kernels take.
    fn direct_padding(&self, g: &ConvGeom) -> Option<usize> {
        let take = self.is_same(g) && super::conv_path().direct() && conv1d_direct::applies(self, g.padding);
        take.then_some(g.padding)
    }

    /// The padding of a stride-1 "same" convolution that Winograd's F(4, 5) takes.
    fn winograd_padding(&self, g: &ConvGeom) -> Option<usize> {
        let take = self.is_same(g) && super::conv_path().winograd() && conv1d_winograd::applies(self, g.padding);
        take.then_some(g.padding)
    }

    /// Whether `g` makes a stride-1 "same" convolution of this kernel (output length = input
    /// length).
    fn is_same(&self, g: &ConvGeom) -> bool {
        g.stride == 1 && g.in_dilation == 1 && self.k == 2 * g.padding + 1
    }
}

/// A stride-1 "same" convolution as K GEMMs over the flattened `(b, l)` axis, tap `kk` reading
/// the input shifted by `kk − p`. Near each sample's ends the shift reads the neighbouring
/// sample where the padded convolution reads zeros; those few columns are subtracted again by
/// one small strided GEMM per (boundary position, tap).
mod shifted {
    use super::{Acc, Dims, Mat, gemm_into, gemm_serial, sum_over_chunks};

    /// `(lo, kk, off)` for every output position `lo` near an end whose tap `kk` falls outside the
    /// sample, with the flat shift `off = kk − p`; and the samples `b` whose flat source is in range.
    fn invalid_taps(d: Dims, p: usize) -> impl Iterator<Item = (usize, usize, isize, std::ops::Range<usize>)> {
        let l = d.l as isize;
        (0..d.l).filter(move |&lo| lo < p || lo + p >= d.l).flat_map(move |lo| {
            (0..d.k).filter_map(move |kk| {
                let off = kk as isize - p as isize;
                let src = lo as isize + off;
                if (0..l).contains(&src) {
                    return None;
                }
                // The flat source b·L + src is in [0, N) for these samples.
                let bs = if src < 0 { 1..d.b } else { 0..d.b.saturating_sub(1) };
                Some((lo, kk, off, bs))
            })
        })
    }

    /// The flat columns `[n0, n1)` for which the shifted source `n + off` is inside `[0, N)`.
    fn range(n: usize, off: isize) -> (usize, usize) {
        ((-off).max(0) as usize, (n as isize - off.max(0)) as usize)
    }

    /// `y [Cout, N] += Σ_kk W[:, :, kk] · x[:, · + kk − p]` (y holds the bias).
    pub(super) fn forward(x: &[f32], w: &[f32], y: &mut [f32], d: Dims, p: usize) {
        let (n, ck) = (d.n(), d.cin * d.k);
        for kk in 0..d.k {
            let off = kk as isize - p as isize;
            let (n0, n1) = range(n, off);
            let src = (n0 as isize + off) as usize;
            gemm_into(
                d.cout,
                n1 - n0,
                d.cin,
                y,
                (n0, n, 1),
                Acc::Add,
                Mat::new(w, kk, ck, d.k),
                Mat::new(x, src, n, 1),
            );
        }
        for (lo, kk, off, bs) in invalid_taps(d, p) {
            let col = bs.start * d.l + lo;
            let src = (col as isize + off) as usize;
            let count = bs.len();
            gemm_into(
                d.cout,
                count,
                d.cin,
                y,
                (col, n, d.l),
                Acc::Sub,
                Mat::new(w, kk, ck, d.k),
                Mat::new(x, src, n, d.l),
            );
        }
    }

    /// `dw [Cout, Cin, K]` and `dx [Cin, N]` from `dy [Cout, N]`.
    pub(super) fn backward(x: &[f32], w: &[f32], dy: &[f32], dx: &mut [f32], dw: &mut [f32], d: Dims, p: usize) {
        let (n, ck) = (d.n(), d.cin * d.k);
        // dW[:, :, kk] = dy[:, n0..n1] · x[:, shifted]ᵀ, summed over chunks of the columns.
        let sum = sum_over_chunks(n, dw.len(), |c0, c1, part| {
            for kk in 0..d.k {
                let off = kk as isize - p as isize;
                let (n0, n1) = range(n, off);
                let (n0, n1) = (n0.max(c0), n1.min(c1));
                if n0 < n1 {
                    let src = (n0 as isize + off) as usize;
                    let (dyk, xk) = (Mat::new(dy, n0, n, 1), Mat::new(x, src, 1, n));
                    gemm_serial(d.cout, d.cin, n1 - n0, part, (kk, ck, d.k), Acc::Set, dyk, xk);
                }
            }
        });
        dw.copy_from_slice(&sum);
        for kk in 0..d.k {
            let off = kk as isize - p as isize;
            let (n0, n1) = range(n, off);
            let src = (n0 as isize + off) as usize;
            // dx[:, shifted] += W[:, :, kk]ᵀ · dy[:, n0..n1]
            gemm_into(
                d.cin,
                n1 - n0,
                d.cout,
                dx,
                (src, n, 1),
                Acc::Add,
                Mat::new(w, kk, d.k, ck),
                Mat::new(dy, n0, n, 1),
            );
        }
        for (lo, kk, off, bs) in invalid_taps(d, p) {
            let col = bs.start * d.l + lo;
            let src = (col as isize + off) as usize;
            let count = bs.len();
            let dyc = Mat::new(dy, col, n, d.l);
            gemm_into(d.cout, d.cin, count, dw, (kk, ck, d.k), Acc::Sub, dyc, Mat::new(x, src, d.l, n));
            gemm_into(d.cin, count, d.cout, dx, (src, n, d.l), Acc::Sub, Mat::new(w, kk, d.k, ck), dyc);
        }
    }
}

thread_local! {
    /// The im2col matrix (see [`super::with_scratch`]).
    static COLS: std::cell::Cell<Vec<f32>> = const { std::cell::Cell::new(Vec::new()) };
}

/// Runs `f` on this thread's reusable column buffer.
fn with_cols<R>(f: impl FnOnce(&mut Vec<f32>) -> R) -> R {
    super::with_scratch(&COLS, f)
}

/// Runs `f` on `cols[(ci·K + kk), (b·Lout + lo)] = x[ci, b, source(lo, kk)]` (0 where none).
fn with_im2col<R>(x: &[f32], d: Dims, g: &ConvGeom, f: impl FnOnce(&[f32]) -> R) -> R {
    with_cols(|cols| {
        cols.resize(d.cin * d.k * d.n(), 0.0);
        cols.par_chunks_mut(d.n()).with_min_len(min_len(d.cin * d.k)).enumerate().for_each(|(row, out)| {
            let (ci, kk) = (row / d.k, row % d.k);
            let (first, lo_step, i0, in_step, count) = g.taps(kk, d.l, d.lout);
            for b in 0..d.b {
                let xr = &x[(ci * d.b + b) * d.l..][..d.l];
                let o = &mut out[b * d.lout..][..d.lout];
                if lo_step == 1 && in_step == 1 {
                    o[..first].fill(0.0);
                    o[first..first + count].copy_from_slice(&xr[i0..i0 + count]);
                    o[first + count..].fill(0.0);
                } else {
                    o.fill(0.0);
                    for (v, &src) in
                        o[first..].iter_mut().step_by(lo_step).zip(xr[i0..].iter().step_by(in_step)).take(count)
                    {
                        *v = src;
                    }
                }
            }
        });
        f(cols)
    })
}

/// A kernel as the fast paths lay it out, packed on their first call, for callers whose weights
/// stay fixed (the inference network).
#[derive(Default)]
pub(crate) struct Packed {
    direct: OnceLock<Vec<f32>>,
    winograd: OnceLock<Vec<f32>>,
}

/// `y [Cout, B·Lout] += W [Cout, Cin·K] · cols(x)` on raw slices (`y` holds the bias, or whatever
/// the caller adds the convolution to): the forward of [`Conv1d`] and of the inference network.
pub(crate) fn forward_into(x: &[f32], w: &[f32], packed: Option<&Packed>, y: &mut [f32], d: Dims, g: &ConvGeom) {
    let n = d.n();
    if let Some(p) = d.winograd_padding(g) {
        let packed =
            packed.map(|c| c.winograd.get_or_init(|| conv1d_winograd::pack_forward(w, d.cout, d.cin)).as_slice());
        conv1d_winograd::forward(x, w, packed, y, d, p);
    } else if let Some(p) = d.direct_padding(g) {
        let packed =
            packed.map(|c| c.direct.get_or_init(|| conv1d_direct::pack_forward(w, d.cout, d.cin, d.k)).as_slice());
        conv1d_direct::forward(x, w, packed, y, d, p);
    } else if let Some(p) = d.same_padding(g) {
        shifted::forward(x, w, y, d, p);
    } else {
        with_im2col(x, d, g, |cols| {
            let ck = d.cin * d.k;
            gemm_into(d.cout, n, ck, y, (0, n, 1), Acc::Add, Mat::new(w, 0, ck, 1), Mat::new(cols, 0, n, 1));
        });
    }
}

/// `conv1d(x [Cin, B, L], w [Cout, Cin, K], bias [Cout]) → [Cout, B, Lout]`.
pub(super) struct Conv1d(pub ConvGeom);

impl CustomOp3 for Conv1d {
    fn name(&self) -> &'static str {
        "tmpd-conv1d"
    }

    fn cpu_fwd(
        &self,
        sx: &CpuStorage,
        lx: &Layout,
        sw: &CpuStorage,
        lw: &Layout,
        sb: &CpuStorage,
        lb: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let d = Dims::new(lx, lw, &self.0)?;
        let (x, w, bias) = (input_slice(sx, lx)?, input_slice(sw, lw)?, input_slice(sb, lb)?);
        let mut y = vec![0f32; d.out_len()];
        y.par_chunks_mut(d.n()).with_min_len(min_len(d.cout)).zip(bias).for_each(|(row, &v)| row.fill(v));
        forward_into(x, w, None, &mut y, d, &self.0);
        Ok((CpuStorage::F32(y), Shape::from((d.cout, d.b, d.lout))))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        bias: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let packed = x.apply_op3_no_bwd(w, &grad.contiguous()?, &Conv1dBackward(self.0))?;
        let (nx, nw) = (x.elem_count(), w.elem_count());
        let dx = packed.narrow(0, 0, nx)?.reshape(x.shape())?;
        let dw = packed.narrow(0, nx, nw)?.reshape(w.shape())?;
        let db = packed.narrow(0, nx + nw, bias.elem_count())?.reshape(bias.shape())?;
        Ok((Some(dx), Some(dw), Some(db)))
    }
}

/// `(x, w, dy) → [dx | dw | db]` flattened.
struct Conv1dBackward(ConvGeom);

impl CustomOp3 for Conv1dBackward {
    fn name(&self) -> &'static str {
        "tmpd-conv1d-backward"
    }

    fn cpu_fwd(
        &self,
        sx: &CpuStorage,
        lx: &Layout,
        sw: &CpuStorage,
        lw: &Layout,
        sg: &CpuStorage,
        lg: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let d = Dims::new(lx, lw, &self.0)?;
        let (x, w, dy) = (input_slice(sx, lx)?, input_slice(sw, lw)?, input_slice(sg, lg)?);
        let (n, ck) = (d.n(), d.cin * d.k);
        let gm = dy; // [Cout, N]
        let (nx, nw) = (d.b * d.cin * d.l, d.cout * ck);
        let mut out = vec![0f32; nx + nw + d.cout];
        let (dx, rest) = out.split_at_mut(nx);
        let (dw, db) = rest.split_at_mut(nw);
        for (co, v) in db.iter_mut().enumerate() {
            *v = super::group_norm_mish::row_sum(&gm[co * n..][..n]);
        }
        if let Some(p) = d.winograd_padding(&self.0) {
            conv1d_winograd::backward_weight(x, gm, dw, d, p);
            conv1d_winograd::backward_input(w, gm, dx, d, p);
        } else if let Some(p) = d.direct_padding(&self.0) {
            conv1d_direct::backward_weight(x, gm, dw, d, p);
            conv1d_direct::backward_input(w, gm, dx, d, p);
        } else if let Some(p) = d.same_padding(&self.0) {
            shifted::backward(x, w, gm, dx, dw, d, p);
        } else {
            im2col_backward(x, w, gm, dx, dw, d, &self.0);
        }
        let len = out.len();
        Ok((CpuStorage::F32(out), Shape::from(len)))
    }
}

/// `dw [Cout, Cin·K]` and `dx [Cin, B, L]` of a convolution by im2col: `dW = gm · colsᵀ`, then
/// `dcols = Wᵀ · gm` summed back into the input positions (col2im).
fn im2col_backward(x: &[f32], w: &[f32], gm: &[f32], dx: &mut [f32], dw: &mut [f32], d: Dims, g: &ConvGeom) {
    let (n, ck, nw) = (d.n(), d.cin * d.k, d.cout * d.cin * d.k);
    // dW[Cout, Cin·K] = gm[Cout, N] · colsᵀ
    with_im2col(x, d, g, |cols| {
        let sum = sum_over_chunks(n, nw, |k0, k1, part| {
            let (g, c) = (Mat::new(gm, k0, n, 1), Mat::new(cols, k0, 1, n));
            gemm_serial(d.cout, ck, k1 - k0, part, (0, ck, 1), Acc::Set, g, c);
        });
        dw.copy_from_slice(&sum);
    });
    // dcols[Cin·K, N] = Wᵀ · gm
    with_cols(|dcols| {
        dcols.resize(ck * n, 0.0);
        gemm_into(ck, n, d.cout, dcols, (0, n, 1), Acc::Set, Mat::new(w, 0, 1, ck), Mat::new(gm, 0, n, 1));
        // col2im, one input channel per task.
        let taps: Vec<_> = (0..d.k).map(|kk| g.taps(kk, d.l, d.lout)).collect();
        dx.par_chunks_mut(d.b * d.l).with_min_len(min_len(d.cin)).enumerate().for_each(|(ci, dxc)| {
            for b in 0..d.b {
                let row = &mut dxc[b * d.l..][..d.l];
                for (kk, &(first, lo_step, i0, in_step, count)) in taps.iter().enumerate() {
                    let src = &dcols[(ci * d.k + kk) * n + b * d.lout..][..d.lout];
                    for (v, &s) in
                        row[i0..].iter_mut().step_by(in_step).zip(src[first..].iter().step_by(lo_step)).take(count)
                    {
                        *v += s;
                    }
                }
            }
        });
    });
}
