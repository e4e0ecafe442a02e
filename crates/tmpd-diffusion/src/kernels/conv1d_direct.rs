//! Stride-1 "same" convolutions computed directly with SIMD intrinsics, without a GEMM: forward, input
//! gradient and kernel gradient. The GEMM paths pack (transpose) their operands on every call;
//! on the U-Net's shapes (inner dimension Cin·K of 10–1280, the kernel gradient's inner dimension
//! the B·L positions with both operands running along it) the packing cost as much as the
//! multiply-adds, and the kernel gradient ran at a quarter of the forward's rate.
//!
//! Each sample's row is copied once into a zero-padded buffer (`p` zeros at both ends), so every
//! tap is a plain unaligned load and no sample reads its neighbour. The register tile is 4 output
//! rows × 6 vectors of 16 positions (24 accumulators); the weights are packed per tile so that
//! one tap of the four rows is four consecutive floats to broadcast. On AVX2 + FMA the same
//! blocks of 16 positions are two 8-lane vectors, one block per tile (8 accumulators of the 16
//! registers). Taken where the CPU has either and `L` is a multiple of 16 (a block never
//! straddles two samples); elsewhere the GEMM paths run.
//!
//! The sums run in a fixed order that does not depend on the number of threads (the kernel
//! gradient is split by output rows, never by positions).

use super::Isa;
use super::conv1d::Dims;
use rayon::prelude::*;

const LANES: usize = 16;
/// Output rows per register tile.
pub(super) const ROWS: usize = 4;
/// Vectors of positions per register tile.
const VECS: usize = 6;
/// Positions per panel of the correlation (four tiles).
const PANEL: usize = 4 * VECS * LANES;
/// Inputs per block of the correlation.
const IN_BLOCK: usize = 64;
/// Positions per block of the kernel gradient (its rows of `dy` stay in L1 across the inputs).
const GRAD_BLOCK: usize = 64 * LANES;

thread_local! {
    /// The zero-padded rows (see [`super::with_scratch`]).
    static PADDED: std::cell::Cell<Vec<f32>> = const { std::cell::Cell::new(Vec::new()) };
}

/// Whether the direct kernels run a stride-1 convolution with padding `p` on these dims.
pub(super) fn applies(d: &Dims, p: usize) -> bool {
    let shape =
        d.l > 0 && d.l.is_multiple_of(LANES) && d.k == 2 * p + 1 && d.k <= 7 && d.b > 0 && d.cin > 0 && d.cout > 0;
    shape && Isa::detect().is_some()
}

/// Runs `f` on `x [C, B, L]` copied to `[C, B, p + L + p]`, zeros at both ends of every sample,
/// in this thread's reusable buffer.
fn with_padded<R>(x: &[f32], c: usize, s: Shape, f: impl FnOnce(&[f32]) -> R) -> R {
    let (l, p) = (s.l, s.p);
    assert_eq!(x.len(), c * s.n(), "direct conv: input of {} values, not {c} × {} × {l}", x.len(), s.b);
    super::with_scratch(&PADDED, |out| {
        // Every element is written below: no zeroing pass over the whole buffer.
        out.resize(c * s.row_len(), 0.0);
        for (src, dst) in x.chunks_exact(l).zip(out.chunks_exact_mut(l + 2 * p)) {
            dst[..p].fill(0.0);
            dst[p..p + l].copy_from_slice(src);
            dst[p + l..].fill(0.0);
        }
        f(out)
    })
}

/// The weights `w(o, i, kk)` of `outs × ins × k` packed per tile of [`ROWS`] outputs as
/// `[tile][i][kk][row]`, zero beyond the last output.
fn pack(outs: usize, ins: usize, k: usize, w: impl Fn(usize, usize, usize) -> f32) -> Vec<f32> {
    let tiles = outs.div_ceil(ROWS);
    let mut packed = vec![0f32; tiles * ins * k * ROWS];
    for o in 0..outs {
        let tile = &mut packed[o / ROWS * ins * k * ROWS..][..ins * k * ROWS];
        for (ik, v) in tile.iter_mut().skip(o % ROWS).step_by(ROWS).enumerate() {
            *v = w(o, ik / k, ik % k);
        }
    }
    packed
}

/// A forward kernel `w [Cout, Cin, K]` packed for [`forward`] (for weights that stay fixed across
/// calls, such as the sampler's network).
pub(super) fn pack_forward(w: &[f32], cout: usize, cin: usize, k: usize) -> Vec<f32> {
    pack(cout, cin, k, |o, i, kk| w[(o * cin + i) * k + kk])
}

/// A layer's geometry as the tiles see it: `b` samples of length `l`, `k` taps, `p` zeros of
/// padding at each end of a sample.
#[derive(Clone, Copy)]
pub(super) struct Shape {
    pub(super) b: usize,
    pub(super) l: usize,
    k: usize,
    pub(super) p: usize,
}

impl Shape {
    /// The geometry of a convolution on `d` with padding `p`.
    pub(super) fn of(d: &Dims, p: usize) -> Self {
        Self { b: d.b, l: d.l, k: d.k, p }
    }

    /// Positions (columns) of all samples.
    pub(super) fn n(&self) -> usize {
        self.b * self.l
    }

    /// Length of one channel's padded rows.
    fn row_len(&self) -> usize {
        self.b * (self.l + 2 * self.p)
    }
}

/// Where the vector of positions starting at flat column `n` reads in the padded rows (tap 0).
#[inline(always)]
fn padded_offset(n: usize, l: usize, p: usize) -> usize {
    n / l * (l + 2 * p) + n % l
}

/// `y [outs, N] += Σ_i Σ_kk w(o, i, kk) · x[i, · + kk − p]` with `x [ins, B, L]` zero outside each
/// sample, on packed weights (see [`pack`]). Blocked like a GEMM: a panel of [`PANEL`] positions
/// of [`IN_BLOCK`] inputs stays in L2 while every output tile passes over it, instead of every
/// tile streaming all of `x` (up to 1.3 MB on the U-Net's widest layer).
fn correlate(x: &[f32], packed: &[f32], y: &mut [f32], outs: usize, ins: usize, shape: Shape) {
    let (n, row_len, k) = (shape.n(), shape.row_len(), shape.k);
    let tile_len = ins * k * ROWS;
    with_padded(x, ins, shape, |xp| {
        let Some(isa) = Isa::detect() else { unreachable!("`applies` checked the instruction set") };
        // The output rows of the tiles from `t0` on.
        let run = |t0: usize, rows: &mut [f32]| {
            for i0 in (0..ins).step_by(IN_BLOCK) {
                let i1 = (i0 + IN_BLOCK).min(ins);
                let xs = &xp[i0 * row_len..i1 * row_len];
                for p0 in (0..n).step_by(PANEL) {
                    let p1 = (p0 + PANEL).min(n);
                    for (t, tile_rows) in rows.chunks_mut(ROWS * n).enumerate() {
                        let valid = tile_rows.len() / n;
                        let wt = &packed[(t0 + t) * tile_len + i0 * k * ROWS..][..(i1 - i0) * k * ROWS];
                        let mut n0 = p0;
                        while n0 < p1 {
                            let vecs = ((p1 - n0) / LANES).min(VECS);
                            simd::correlate_tile(isa, xs, wt, tile_rows, valid, n0, vecs, i1 - i0, shape);
                            n0 += vecs * LANES;
                        }
                    }
                }
            }
        };
        super::over_tiles(&mut y[..outs * n], outs.div_ceil(ROWS), ROWS * n, run);
    });
}

/// `y [Cout, N] += conv(x [Cin, B, L], w [Cout, Cin, K])` (y holds the bias), with `w` already
/// packed by [`pack_forward`] when given.
pub(super) fn forward(x: &[f32], w: &[f32], packed: Option<&[f32]>, y: &mut [f32], d: Dims, p: usize) {
    let fresh;
    let packed = match packed {
        Some(packed) => packed,
        None => {
            fresh = pack_forward(w, d.cout, d.cin, d.k);
            &fresh
        }
    };
    correlate(x, packed, y, d.cout, d.cin, Shape::of(&d, p));
}

/// `dx [Cin, N] += convᵀ(dy [Cout, N])`: the correlation of `dy` with the kernel transposed and
/// flipped, `w'[i, o, kk] = w[o, i, K − 1 − kk]`.
pub(super) fn backward_input(w: &[f32], dy: &[f32], dx: &mut [f32], d: Dims, p: usize) {
    let (cin, k) = (d.cin, d.k);
    let packed = pack(cin, d.cout, k, |i, o, kk| w[(o * cin + i) * k + (k - 1 - kk)]);
    correlate(dy, &packed, dx, cin, d.cout, Shape::of(&d, p));
}

/// `dw [Cout, Cin, K] = Σ_n dy[o, n] · x[i, n + kk − p]` (overwrites `dw`).
pub(super) fn backward_weight(x: &[f32], dy: &[f32], dw: &mut [f32], d: Dims, p: usize) {
    let shape = Shape::of(&d, p);
    let (cin, k, n) = (d.cin, d.k, shape.n());
    assert!(dw.len() == d.cout * cin * k && dy.len() == d.cout * n, "direct conv: gradient sizes");
    dw.fill(0.0);
    with_padded(x, cin, shape, |xp| {
        let Some(isa) = Isa::detect() else { unreachable!("`applies` checked the instruction set") };
        let run = |t: usize, rows: &mut [f32]| {
            let valid = rows.len() / (cin * k);
            let dy_rows = &dy[t * ROWS * n..][..valid * n];
            let mut n0 = 0;
            while n0 < n {
                let len = (n - n0).min(GRAD_BLOCK);
                for i in 0..cin {
                    simd::weight_grad_tile(isa, xp, dy_rows, rows, valid, n0, len, i, cin, shape);
                }
                n0 += len;
            }
        };
        let tile = ROWS * cin * k;
        if super::threads() > 1 {
            dw.par_chunks_mut(tile).enumerate().for_each(|(t, rows)| run(t, rows));
        } else {
            dw.chunks_mut(tile).enumerate().for_each(|(t, rows)| run(t, rows));
        }
    });
}

/// The AVX-512 and AVX2 tiles. Every load is inside its slice: the callers keep `n0 + vecs·16 ≤ N` and
/// the padded rows hold `p` zeros beyond each sample's ends, so tap `kk ≤ 2p` of the last
/// position of a sample reads at most the last padding zero.
// Index loops over the register tiles read as the tiles are drawn (rows × vectors, rows × taps).
#[allow(unsafe_code, clippy::too_many_arguments, clippy::needless_range_loop)]
mod simd {
    use super::{LANES, ROWS, Shape, VECS, padded_offset};
    use crate::kernels::Isa;
    #[cfg(target_arch = "x86_64")]
    use std::arch::x86_64::*;

    /// One tile of [`super::correlate`]: rows `[0, valid)` of `rows [valid, N]`, columns
    /// `[n0, n0 + vecs·16)`.
    pub(super) fn correlate_tile(
        isa: Isa,
        xp: &[f32],
        wt: &[f32],
        rows: &mut [f32],
        valid: usize,
        n0: usize,
        vecs: usize,
        ins: usize,
        s: Shape,
    ) {
        let (n, k) = (s.n(), s.k);
        // Taps reach 2p past a position: the padded rows end exactly there.
        assert!(k == 2 * s.p + 1 && k <= 7 && s.l.is_multiple_of(LANES) && s.l > 0);
        assert!((1..=ROWS).contains(&valid) && rows.len() >= valid * n && (1..=VECS).contains(&vecs));
        assert!(n0 + vecs * LANES <= n && xp.len() == ins * s.row_len() && wt.len() == ins * k * ROWS);
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `applies` checked the instruction set; the assertions above bound every access
        // (see the module comment).
        unsafe {
            if !isa.avx512() {
                for j in 0..vecs {
                    correlate_avx2(xp, wt, rows, valid, n0 + j * LANES, ins, s);
                }
                return;
            }
            match vecs {
                6 => correlate_avx512::<6>(xp, wt, rows, valid, n0, ins, s),
                5 => correlate_avx512::<5>(xp, wt, rows, valid, n0, ins, s),
                4 => correlate_avx512::<4>(xp, wt, rows, valid, n0, ins, s),
                3 => correlate_avx512::<3>(xp, wt, rows, valid, n0, ins, s),
                2 => correlate_avx512::<2>(xp, wt, rows, valid, n0, ins, s),
                _ => correlate_avx512::<1>(xp, wt, rows, valid, n0, ins, s),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        unreachable!("the direct kernels run on x86-64 only");
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn correlate_avx512<const V: usize>(
        xp: &[f32],
        wt: &[f32],
        rows: &mut [f32],
        valid: usize,
        n0: usize,
        ins: usize,
        s: Shape,
    ) {
        let (n, l, k, p, row_len) = (s.n(), s.l, s.k, s.p, s.row_len());
        let mut base = [0usize; V];
        for (j, o) in base.iter_mut().enumerate() {
            *o = padded_offset(n0 + j * LANES, l, p);
        }
        let y = rows.as_mut_ptr();
        let mut acc = [[_mm512_setzero_ps(); V]; ROWS];
        for (r, acc_r) in acc.iter_mut().enumerate().take(valid) {
            for (j, a) in acc_r.iter_mut().enumerate() {
                // SAFETY: row r < valid, column n0 + 16j + 15 < N.
                *a = unsafe { _mm512_loadu_ps(y.add(r * n + n0 + j * LANES)) };
            }
        }
        let (x, w) = (xp.as_ptr(), wt.as_ptr());
        for i in 0..ins {
            for kk in 0..k {
                // SAFETY: i < ins, kk < k: inside the packed tile and the padded row.
                let (wp, xr) = unsafe { (w.add((i * k + kk) * ROWS), x.add(i * row_len + kk)) };
                let mut xv = [_mm512_setzero_ps(); V];
                for (j, v) in xv.iter_mut().enumerate() {
                    *v = unsafe { _mm512_loadu_ps(xr.add(base[j])) };
                }
                for (r, acc_r) in acc.iter_mut().enumerate() {
                    let wv = unsafe { _mm512_set1_ps(*wp.add(r)) };
                    for j in 0..V {
                        acc_r[j] = _mm512_fmadd_ps(wv, xv[j], acc_r[j]);
                    }
                }
            }
        }
        for (r, acc_r) in acc.iter().enumerate().take(valid) {
            for (j, a) in acc_r.iter().enumerate() {
                unsafe { _mm512_storeu_ps(y.add(r * n + n0 + j * LANES), *a) };
            }
        }
    }

    /// What a kernel-gradient block reads (see [`weight_grad_tile`]).
    #[derive(Clone, Copy)]
    struct GradTile<'a> {
        xp: &'a [f32],
        dy_rows: &'a [f32],
        valid: usize,
        n0: usize,
        len: usize,
        i: usize,
        ins: usize,
        s: Shape,
    }

    /// One block of [`super::backward_weight`]: adds `Σ dy[r, m] · x[i, m + kk − p]` over the
    /// positions `m ∈ [n0, n0 + len)` to `dw_rows[r, i, kk]` for the rows `r < valid`.
    pub(super) fn weight_grad_tile(
        isa: Isa,
        xp: &[f32],
        dy_rows: &[f32],
        dw_rows: &mut [f32],
        valid: usize,
        n0: usize,
        len: usize,
        i: usize,
        ins: usize,
        s: Shape,
    ) {
        let n = s.n();
        let t = GradTile { xp, dy_rows, valid, n0, len, i, ins, s };
        assert!(matches!(s.k, 1 | 3 | 5 | 7) && s.k == 2 * s.p + 1 && s.l.is_multiple_of(LANES) && s.l > 0);
        assert!((1..=ROWS).contains(&valid) && dy_rows.len() == valid * n && dw_rows.len() == valid * ins * s.k);
        assert!(len.is_multiple_of(LANES) && n0 + len <= n && i < ins && xp.len() == ins * s.row_len());
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as in `correlate_tile`.
        unsafe {
            if !isa.avx512() {
                match s.k {
                    1 => weight_grad_avx2::<1>(&t, dw_rows),
                    3 => weight_grad_avx2::<3>(&t, dw_rows),
                    5 => weight_grad_avx2::<5>(&t, dw_rows),
                    _ => weight_grad_avx2::<7>(&t, dw_rows),
                }
                return;
            }
            match s.k {
                1 => weight_grad_avx512::<1>(&t, dw_rows),
                3 => weight_grad_avx512::<3>(&t, dw_rows),
                5 => weight_grad_avx512::<5>(&t, dw_rows),
                _ => weight_grad_avx512::<7>(&t, dw_rows),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        unreachable!("the direct kernels run on x86-64 only");
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn weight_grad_avx512<const K: usize>(t: &GradTile, dw_rows: &mut [f32]) {
        let GradTile { xp, dy_rows, valid, n0, len, i, ins, s } = *t;
        let (n, l, p) = (s.n(), s.l, s.p);
        let xr = unsafe { xp.as_ptr().add(i * s.row_len()) };
        let dy = dy_rows.as_ptr();
        let mut acc = [[_mm512_setzero_ps(); K]; ROWS];
        let mut m = n0;
        while m < n0 + len {
            let off = padded_offset(m, l, p);
            let mut g = [_mm512_setzero_ps(); ROWS];
            for (r, v) in g.iter_mut().enumerate().take(valid) {
                // SAFETY: r < valid, m + 15 < N.
                *v = unsafe { _mm512_loadu_ps(dy.add(r * n + m)) };
            }
            for kk in 0..K {
                // SAFETY: off + kk + 15 lies in the padded row (module comment).
                let xv = unsafe { _mm512_loadu_ps(xr.add(off + kk)) };
                for r in 0..ROWS {
                    acc[r][kk] = _mm512_fmadd_ps(g[r], xv, acc[r][kk]);
                }
            }
            m += LANES;
        }
        for (r, acc_r) in acc.iter().enumerate().take(valid) {
            for (kk, a) in acc_r.iter().enumerate() {
                dw_rows[(r * ins + i) * K + kk] += _mm512_reduce_add_ps(*a);
            }
        }
    }

    /// One block of 16 positions of [`correlate_avx512`] as two 8-lane vectors per row.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn correlate_avx2(xp: &[f32], wt: &[f32], rows: &mut [f32], valid: usize, n0: usize, ins: usize, s: Shape) {
        let (n, l, k, p, row_len) = (s.n(), s.l, s.k, s.p, s.row_len());
        let base = padded_offset(n0, l, p);
        let y = rows.as_mut_ptr();
        let mut acc = [[_mm256_setzero_ps(); 2]; ROWS];
        for (r, acc_r) in acc.iter_mut().enumerate().take(valid) {
            for (h, a) in acc_r.iter_mut().enumerate() {
                // SAFETY: row r < valid, column n0 + 8h + 7 < N.
                *a = unsafe { _mm256_loadu_ps(y.add(r * n + n0 + 8 * h)) };
            }
        }
        let (x, w) = (xp.as_ptr(), wt.as_ptr());
        for i in 0..ins {
            for kk in 0..k {
                // SAFETY: as in `correlate_avx512`.
                let (wp, xr) = unsafe { (w.add((i * k + kk) * ROWS), x.add(i * row_len + kk + base)) };
                let xv = unsafe { [_mm256_loadu_ps(xr), _mm256_loadu_ps(xr.add(8))] };
                for (r, acc_r) in acc.iter_mut().enumerate() {
                    let wv = unsafe { _mm256_set1_ps(*wp.add(r)) };
                    acc_r[0] = _mm256_fmadd_ps(wv, xv[0], acc_r[0]);
                    acc_r[1] = _mm256_fmadd_ps(wv, xv[1], acc_r[1]);
                }
            }
        }
        for (r, acc_r) in acc.iter().enumerate().take(valid) {
            for (h, a) in acc_r.iter().enumerate() {
                unsafe { _mm256_storeu_ps(y.add(r * n + n0 + 8 * h), *a) };
            }
        }
    }

    /// [`weight_grad_avx512`] on 8-lane vectors, two rows at a time (`2·K` accumulators).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn weight_grad_avx2<const K: usize>(t: &GradTile, dw_rows: &mut [f32]) {
        let GradTile { xp, dy_rows, valid, n0, len, i, ins, s } = *t;
        let (n, l, p) = (s.n(), s.l, s.p);
        let xr = unsafe { xp.as_ptr().add(i * s.row_len()) };
        let dy = dy_rows.as_ptr();
        for r0 in (0..valid).step_by(2) {
            let pair = (valid - r0).min(2);
            let mut acc = [[_mm256_setzero_ps(); K]; 2];
            let mut m = n0;
            while m < n0 + len {
                let off = padded_offset(m, l, p);
                for h in 0..2 {
                    let mut g = [_mm256_setzero_ps(); 2];
                    for (r, v) in g.iter_mut().enumerate().take(pair) {
                        // SAFETY: r0 + r < valid, m + 8h + 7 < N.
                        *v = unsafe { _mm256_loadu_ps(dy.add((r0 + r) * n + m + 8 * h)) };
                    }
                    for kk in 0..K {
                        // SAFETY: as in `weight_grad_avx512`.
                        let xv = unsafe { _mm256_loadu_ps(xr.add(off + 8 * h + kk)) };
                        acc[0][kk] = _mm256_fmadd_ps(g[0], xv, acc[0][kk]);
                        acc[1][kk] = _mm256_fmadd_ps(g[1], xv, acc[1][kk]);
                    }
                }
                m += LANES;
            }
            for (r, acc_r) in acc.iter().enumerate().take(pair) {
                for (kk, a) in acc_r.iter().enumerate() {
                    dw_rows[((r0 + r) * ins + i) * K + kk] += sum_avx2(*a);
                }
            }
        }
    }

    /// The sum of an 8-lane vector's lanes.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn sum_avx2(v: __m256) -> f32 {
        let q = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps::<1>(v));
        let h = _mm_add_ps(q, _mm_movehl_ps(q, q));
        _mm_cvtss_f32(_mm_add_ss(h, _mm_shuffle_ps::<1>(h, h)))
    }
}
