//! Fast CPU kernels for the U-Net's hot operations, as candle custom ops with forward and
//! backward: the convolutions by Winograd's F(4, 5) (5 taps), direct SIMD kernels (other stride-1
//! "same" convolutions) or one batched im2col + GEMM, GroupNorm + Mish fused. On other
//! devices (or other dtypes) the same functions fall back to candle's own ops, which are also the
//! reference the kernels are tested against.
//!
//! Tensors are channel-major, `[C, B, L]` (the U-Net runs in that layout): a convolution over all
//! samples is then one GEMM whose output is already the next layer's input.

mod conv1d;
mod conv1d_direct;
mod conv1d_winograd;
mod group_norm_mish;

pub use conv1d::{ConvGeom, ConvPath};
pub(crate) use conv1d::{Dims as ConvDims, Packed as PackedKernel, forward_into as conv1d_into};
pub(crate) use group_norm_mish::{Dims as NormDims, Epilogue, forward_into as group_norm_mish_into, mish as mish_f32};

use candle_core::{CpuStorage, DType, Layout, Result, Tensor};
use std::cell::Cell;

thread_local! {
    static REFERENCE: Cell<bool> = const { Cell::new(false) };
    static SERIAL: Cell<bool> = const { Cell::new(false) };
    static CONV_PATH: Cell<ConvPath> = const { Cell::new(ConvPath::Auto) };
}

/// Proof that the CPU runs the instruction set the SIMD kernels are compiled for: only
/// [`Isa::detect`] makes one, after detecting it, so their `#[target_feature]` calls are sound.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(crate) struct Isa {
    avx512: bool,
}

impl Isa {
    /// The widest the CPU runs, if any: AVX-512 (F and DQ) or AVX2 + FMA (AVX2 where an AVX2
    /// path is forced, see [`force_conv_path`]).
    pub(crate) fn detect() -> Option<Self> {
        #[cfg(target_arch = "x86_64")]
        {
            let narrow = matches!(conv_path(), ConvPath::DirectAvx2 | ConvPath::WinogradAvx2);
            let avx2 = std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma");
            let avx512 =
                std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512dq");
            if avx2 {
                return Some(Self { avx512: avx512 && !narrow });
            }
        }
        None
    }

    /// Whether the kernels run on 512-bit vectors (else on AVX2's 256-bit ones).
    pub(crate) fn avx512(self) -> bool {
        self.avx512
    }
}

/// A thread's reusable scratch buffer (see [`with_scratch`]).
type Scratch = std::thread::LocalKey<Cell<Vec<f32>>>;

/// Runs `f` on this thread's buffer `key`, reused between calls (a fresh multi-megabyte buffer
/// per call costs page faults). Taken out of the thread-local for the call, not borrowed: while
/// `f` waits on a parallel loop, rayon may run another task on this thread (the other half of a
/// split batch) that needs the buffer too; it then gets a fresh one.
fn with_scratch<R>(key: &'static Scratch, f: impl FnOnce(&mut Vec<f32>) -> R) -> R {
    let mut buf = key.take();
    let r = f(&mut buf);
    key.set(buf);
    r
}

/// Makes this thread's "same" convolutions use one algorithm (for tests and measurements).
pub fn force_conv_path(path: ConvPath) {
    CONV_PATH.set(path);
}

pub(crate) fn conv_path() -> ConvPath {
    CONV_PATH.get()
}

/// Runs `f` with this thread's convolutions on the GEMM paths where they would take the fast
/// kernels (Winograd's or the direct ones, by default or forced); a GEMM path forced by
/// [`force_conv_path`] stays.
pub(crate) fn without_fast_kernels<R>(f: impl FnOnce() -> R) -> R {
    /// Puts the thread's path back, also when `f` panics.
    struct Restore(ConvPath);
    impl Drop for Restore {
        fn drop(&mut self) {
            CONV_PATH.set(self.0);
        }
    }
    let _restore = Restore(CONV_PATH.get());
    if !matches!(CONV_PATH.get(), ConvPath::Im2col | ConvPath::Shifted) {
        CONV_PATH.set(ConvPath::Gemm);
    }
    f()
}

/// Makes the kernels called from this thread use candle's ops instead (for comparisons).
pub fn use_reference_ops(on: bool) {
    REFERENCE.set(on);
}

/// Runs `f` with this thread's kernels on this thread only (no inner parallel loops): for callers
/// that split the work across the threads themselves (the inference network splits its batch).
pub fn serial<R>(f: impl FnOnce() -> R) -> R {
    let before = SERIAL.replace(true);
    let r = f();
    SERIAL.set(before);
    r
}

/// The threads a kernel's parallel loop may use.
fn threads() -> usize {
    if SERIAL.get() { 1 } else { rayon::current_num_threads() }
}

/// Runs `run(first, part)` on one run of whole tiles per thread: `out` holds `tiles` tiles of
/// `tile_len` values (the last may be shorter), and `part` starts at tile `first`. Each output
/// is then computed on one thread, in an order that does not depend on the number of threads.
fn over_tiles(out: &mut [f32], tiles: usize, tile_len: usize, run: impl Fn(usize, &mut [f32]) + Sync) {
    use rayon::prelude::*;
    let threads = threads();
    if threads > 1 {
        let per = tiles.div_ceil(threads);
        out.par_chunks_mut(per * tile_len).enumerate().for_each(|(g, part)| run(g * per, part));
    } else {
        run(0, out);
    }
}

/// The `with_min_len` of a kernel's parallel loop over `n` items: all on this thread when
/// [`serial`].
fn min_len(n: usize) -> usize {
    if SERIAL.get() { n.max(1) } else { 1 }
}

fn fast(x: &Tensor) -> bool {
    x.device().is_cpu() && x.dtype() == DType::F32 && !REFERENCE.get()
}

/// The contiguous f32 data of a custom op's input.
fn input_slice<'a>(s: &'a CpuStorage, l: &Layout) -> Result<&'a [f32]> {
    let data = s.as_slice::<f32>()?;
    match l.contiguous_offsets() {
        Some((a, b)) => Ok(&data[a..b]),
        None => candle_core::bail!("tmpd kernel: input is not contiguous"),
    }
}

/// A strided matrix view into a slice: element `(i, j)` is `data[off + i·rs + j·cs]`.
#[derive(Clone, Copy)]
struct Mat<'a> {
    data: &'a [f32],
    off: usize,
    rs: usize,
    cs: usize,
}

impl<'a> Mat<'a> {
    fn new(data: &'a [f32], off: usize, rs: usize, cs: usize) -> Self {
        Self { data, off, rs, cs }
    }

    /// Whether a `rows × cols` view stays inside the slice.
    fn fits(&self, rows: usize, cols: usize, len: usize) -> bool {
        rows == 0 || cols == 0 || self.off + (rows - 1) * self.rs + (cols - 1) * self.cs < len
    }
}

/// How a GEMM's result meets the destination.
#[derive(Clone, Copy, PartialEq)]
enum Acc {
    /// `dst = lhs · rhs`
    Set,
    /// `dst += lhs · rhs`
    Add,
    /// `dst −= lhs · rhs`
    Sub,
}

/// `dst[m×n] (op)= lhs[m×k] · rhs[k×n]` with `dst` viewed like a [`Mat`] at `(off, rs, cs)`,
/// on all threads.
#[allow(clippy::too_many_arguments)]
fn gemm_into(
    m: usize,
    n: usize,
    k: usize,
    dst: &mut [f32],
    dst_view: (usize, usize, usize),
    acc: Acc,
    lhs: Mat,
    rhs: Mat,
) {
    let threads = threads();
    let par = if threads > 1 { gemm::Parallelism::Rayon(threads) } else { gemm::Parallelism::None };
    gemm_with(m, n, k, dst, dst_view, acc, lhs, rhs, par);
}

/// Sums `f(k0, k1, partial)` over chunks `[k0, k1)` of `0..k`, one chunk per thread, each into its
/// own zeroed `len`-element buffer. The GEMM splits its output, not its inner dimension, so a
/// product with a small output and a long inner dimension (a kernel gradient, summed over all
/// samples' positions) needs this to use more than one core.
fn sum_over_chunks(k: usize, len: usize, f: impl Fn(usize, usize, &mut [f32]) + Sync) -> Vec<f32> {
    use rayon::prelude::*;
    let parts = threads().clamp(1, k.max(1));
    (0..parts)
        .into_par_iter()
        .map(|i| {
            let mut partial = vec![0f32; len];
            f(k * i / parts, k * (i + 1) / parts, &mut partial);
            partial
        })
        .reduce_with(|mut a, b| {
            a.iter_mut().zip(&b).for_each(|(x, y)| *x += y);
            a
        })
        .unwrap_or_else(|| vec![0f32; len])
}

/// [`gemm_into`] on the calling thread only.
#[allow(clippy::too_many_arguments)]
fn gemm_serial(
    m: usize,
    n: usize,
    k: usize,
    dst: &mut [f32],
    dst_view: (usize, usize, usize),
    acc: Acc,
    lhs: Mat,
    rhs: Mat,
) {
    gemm_with(m, n, k, dst, dst_view, acc, lhs, rhs, gemm::Parallelism::None);
}

#[allow(clippy::too_many_arguments, unsafe_code)]
fn gemm_with(
    m: usize,
    n: usize,
    k: usize,
    dst: &mut [f32],
    (off, rs, cs): (usize, usize, usize),
    acc: Acc,
    lhs: Mat,
    rhs: Mat,
    par: gemm::Parallelism,
) {
    assert!(m == 0 || n == 0 || off + (m - 1) * rs + (n - 1) * cs < dst.len(), "gemm: destination too small");
    assert!(lhs.fits(m, k, lhs.data.len()) && rhs.fits(k, n, rhs.data.len()), "gemm: operand too small");
    if m == 0 || n == 0 {
        return;
    }
    let beta = if acc == Acc::Sub { -1.0 } else { 1.0 };
    // SAFETY: the assertions above keep every access inside the slices; `dst` is exclusively
    // borrowed and never aliases the operands.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr().add(off),
            cs as isize,
            rs as isize,
            acc != Acc::Set,
            lhs.data.as_ptr().add(lhs.off),
            lhs.cs as isize,
            lhs.rs as isize,
            rhs.data.as_ptr().add(rhs.off),
            rhs.cs as isize,
            rhs.rs as isize,
            1.0,
            beta,
            false,
            false,
            false,
            par,
        );
    }
}

/// `conv1d(x [Cin, B, L], w [Cout, Cin, K]) + bias [Cout]` → `[Cout, B, Lout]`.
pub fn conv1d(x: &Tensor, w: &Tensor, bias: &Tensor, geom: ConvGeom) -> Result<Tensor> {
    if fast(x) {
        x.contiguous()?.apply_op3(&w.contiguous()?, &bias.contiguous()?, conv1d::Conv1d(geom))
    } else {
        conv1d_reference(x, w, bias, geom)
    }
}

/// [`conv1d`] with candle's ops: one matmul per kernel tap over the (zero-stuffed, padded)
/// input. Not `Tensor::conv1d`: candle 0.11's conv1d backward is wrong on the CPU (its kernel
/// gradient always, its input gradient for 1×1 and strided kernels; see `tests/kernels.rs`).
pub fn conv1d_reference(x: &Tensor, w: &Tensor, bias: &Tensor, geom: ConvGeom) -> Result<Tensor> {
    let x = x.transpose(0, 1)?;
    let (b, cin, l) = x.dims3()?;
    let (cout, _, k) = w.dims3()?;
    let (d, s, p) = (geom.in_dilation, geom.stride, geom.padding);
    let lout = geom.out_len(l, k);
    let dilated = if d > 1 {
        let zeros = Tensor::zeros((b, cin, l, d - 1), x.dtype(), x.device())?;
        Tensor::cat(&[&x.unsqueeze(3)?, &zeros], 3)?.reshape((b, cin, l * d))?.narrow(2, 0, (l - 1) * d + 1)?
    } else {
        x.clone()
    };
    let len = dilated.dim(2)?;
    // Left padding p; right padding so that every tap can take s·Lout samples.
    let right = (k - 1 + s * lout).saturating_sub(len + p).max(p);
    let padded = Tensor::cat(
        &[
            &Tensor::zeros((b, cin, p), x.dtype(), x.device())?,
            &dilated,
            &Tensor::zeros((b, cin, right), x.dtype(), x.device())?,
        ],
        2,
    )?;
    let mut y = bias.reshape((1, cout, 1))?.broadcast_as((b, cout, lout))?.contiguous()?;
    for kk in 0..k {
        let taps = padded.narrow(2, kk, s * lout)?.reshape((b, cin, lout, s))?.narrow(3, 0, 1)?.squeeze(3)?;
        let wk = w.narrow(2, kk, 1)?.squeeze(2)?.contiguous()?;
        y = (y + wk.broadcast_matmul(&taps.contiguous()?)?)?;
    }
    y.transpose(0, 1)?.contiguous()
}

/// `mish(group_norm(x) · γ + β)` over `groups` channel groups of `x [C, B, L]`.
pub fn group_norm_mish(x: &Tensor, gamma: &Tensor, beta: &Tensor, groups: usize, eps: f64) -> Result<Tensor> {
    if fast(x) {
        x.contiguous()?.apply_op3(
            &gamma.contiguous()?,
            &beta.contiguous()?,
            group_norm_mish::GroupNormMish { groups, eps },
        )
    } else {
        group_norm_mish_reference(x, gamma, beta, groups, eps)
    }
}

/// [`group_norm_mish`] with candle's ops.
pub fn group_norm_mish_reference(x: &Tensor, gamma: &Tensor, beta: &Tensor, groups: usize, eps: f64) -> Result<Tensor> {
    let c = gamma.elem_count();
    let norm = candle_nn::GroupNorm::new(gamma.clone(), beta.clone(), c, groups, eps)?;
    let y = crate::model::mish(&candle_core::Module::forward(&norm, &x.transpose(0, 1)?.contiguous()?)?)?;
    y.transpose(0, 1)?.contiguous()
}
