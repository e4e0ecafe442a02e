//! Stride-1 "same" convolutions with 5 taps by Winograd's minimal filtering F(4, 5): forward,
//! input gradient and kernel gradient. A tile of 4 outputs reads 8 inputs; transformed (Toom–Cook
//! at the points 0, ±1, ±2, ±1/2 and ∞) the tile is 8 products instead of 20 multiply-adds, so the
//! sums over the channels, one per transform point, take 2.5× fewer multiply-adds than the direct
//! kernels (`conv1d_direct`), which already run near the FMA peak. The input and output
//! transforms are exact in f32 (small dyadic numbers); the kernel's is rounded once. Results
//! differ from the direct sums by rounding only.
//!
//! Layout: the transformed input `V` keeps a tile's 8 points in consecutive lanes, so the sum over
//! the channels is one FMA per (output, input) pair with the transformed kernel `U`, packed per
//! tile of [`ROWS`] outputs as `[tile][i][row][8]`. On AVX-512 a vector holds two tiles (the
//! kernel's 8 values broadcast to both halves), on AVX2 one. The output transform runs on the
//! accumulators, before they are added to `y`. The kernel gradient sums `(A · dy) ⊙ V` along each
//! channel's tiles and transforms the sums back with `Gᵀ`.
//!
//! Taken where `L` is a multiple of 16 (a register tile's outputs never straddle two samples), on
//! AVX-512 (F + DQ) or AVX2 + FMA. The sums run in a fixed order that does not depend on the
//! number of threads.

use super::Isa;
use super::conv1d::Dims;
use super::conv1d_direct::{ROWS, Shape};
use rayon::prelude::*;
use std::sync::OnceLock;

/// Outputs per tile.
const TILE: usize = 4;
/// Taps.
const K: usize = 5;
/// Transform points (inputs per tile).
const ALPHA: usize = TILE + K - 1;
/// Tiles per register tile of the products (AVX-512: six vectors of two tiles).
const GROUP: usize = 12;
/// Inputs per block of the kernel gradient's register tile.
const GRAD_INS: usize = 4;

thread_local! {
    /// The transformed input `V` (see [`super::with_scratch`]).
    static TRANSFORMED: std::cell::Cell<Vec<f32>> = const { std::cell::Cell::new(Vec::new()) };
    /// A packed kernel (see [`with_packed`]).
    static PACKED: std::cell::Cell<Vec<f32>> = const { std::cell::Cell::new(Vec::new()) };
    /// The kernel gradient in the transformed domain, `dU [Cout][Cin][8]` (a thread's rows).
    static GRAD: std::cell::Cell<Vec<f32>> = const { std::cell::Cell::new(Vec::new()) };
    /// The kernel gradient's transformed output gradient.
    static TRANSFORMED_DY: std::cell::Cell<Vec<f32>> = const { std::cell::Cell::new(Vec::new()) };
}

/// Whether F(4, 5) runs a stride-1 convolution with padding `p` on these dims.
pub(super) fn applies(d: &Dims, p: usize) -> bool {
    d.k == K
        && p == 2
        && d.l > 0
        && d.l.is_multiple_of(16)
        && d.b > 0
        && d.cin > 0
        && d.cout > 0
        && Isa::detect().is_some()
}

/// The transforms: `y = Aᵀ [(G w) ⊙ (Bᵀ d)]` for a tile's inputs `d` (8) and outputs `y` (4).
struct Transforms {
    /// `bt[ξ][q]`: the input transform.
    bt: [[f32; ALPHA]; ALPHA],
    /// `g[ξ][k]`: the kernel transform.
    g: [[f32; K]; ALPHA],
    /// `a[ξ][r]`: the output transform.
    a: [[f32; TILE]; ALPHA],
}

/// Toom–Cook's F(4, 5), from the transposition principle: the correlation of a tile is the
/// transpose of the linear convolution `c = u * w` (u of 4, w of 5, c of 8), which evaluates `u`
/// and `w` at the points, multiplies, and interpolates `c` (at ∞: its leading coefficient). The
/// interpolation's Lagrange scale factors move into `G`, so `Bᵀ` holds the coefficients of
/// `Π_{k≠i}(x − a_k)`: small dyadic numbers, exact in f32.
fn transforms() -> &'static Transforms {
    static T: OnceLock<Transforms> = OnceLock::new();
    T.get_or_init(|| {
        const POINTS: [f64; ALPHA - 1] = [0.0, 1.0, -1.0, 2.0, -2.0, 0.5, -0.5];
        // Ascending coefficients of Π (x − a_k) over the points but `skip`.
        let product = |skip: Option<usize>| {
            let mut c = [0f64; ALPHA];
            c[0] = 1.0;
            for a in POINTS.iter().enumerate().filter(|&(k, _)| Some(k) != skip).map(|(_, &a)| a) {
                for q in (0..ALPHA).rev() {
                    c[q] = if q > 0 { c[q - 1] } else { 0.0 } - a * c[q];
                }
            }
            c
        };
        let mut t = Transforms { bt: [[0.0; ALPHA]; ALPHA], g: [[0.0; K]; ALPHA], a: [[0.0; TILE]; ALPHA] };
        for (i, &ai) in POINTS.iter().enumerate() {
            let scale: f64 = POINTS.iter().enumerate().filter(|&(k, _)| k != i).map(|(_, &ak)| ai - ak).product();
            for (q, c) in product(Some(i)).iter().enumerate() {
                t.bt[i][q] = *c as f32;
            }
            for k in 0..K {
                t.g[i][k] = (ai.powi(k as i32) / scale) as f32;
            }
            for r in 0..TILE {
                t.a[i][r] = ai.powi(r as i32) as f32;
            }
        }
        for (q, c) in product(None).iter().enumerate() {
            t.bt[ALPHA - 1][q] = *c as f32;
        }
        t.g[ALPHA - 1][K - 1] = 1.0;
        t.a[ALPHA - 1][TILE - 1] = 1.0;
        t
    })
}

/// The kernel `w(o, i)` (the 5 taps of a pair) of `outs × ins` transformed and packed into `u` as
/// `[tile][i][row][8]`, zero beyond the last output. On all threads (the training step packs its
/// kernels on every call).
fn pack_into(u: &mut Vec<f32>, outs: usize, ins: usize, w: impl Fn(usize, usize) -> [f32; K] + Sync) {
    let Some(isa) = Isa::detect() else { unreachable!("`applies` checked the instruction set") };
    let tile_len = ins * ROWS * ALPHA;
    // Every element is written below (zero rows beyond `outs` included).
    u.resize(outs.div_ceil(ROWS) * tile_len, 0.0);
    u.par_chunks_mut(tile_len).with_min_len(super::min_len(outs.div_ceil(ROWS))).enumerate().for_each(|(t, ut)| {
        let taps: Vec<[f32; K]> = (0..ins * ROWS)
            .map(|ir| {
                let o = t * ROWS + ir % ROWS;
                if o < outs { w(o, ir / ROWS) } else { [0.0; K] }
            })
            .collect();
        simd::kernel_transform(isa, &taps, ut);
    });
}

/// Runs `f` on the kernel `w(o, i)` packed by [`pack_into`] in this thread's reusable buffer (a
/// fresh one per call costs page faults: the training step packs every kernel on every call).
fn with_packed<R>(
    outs: usize,
    ins: usize,
    w: impl Fn(usize, usize) -> [f32; K] + Sync,
    f: impl FnOnce(&[f32]) -> R,
) -> R {
    super::with_scratch(&PACKED, |u| {
        pack_into(u, outs, ins, w);
        f(u)
    })
}

/// A forward kernel `w [Cout, Cin, 5]` packed for [`forward`] (for weights that stay fixed).
pub(super) fn pack_forward(w: &[f32], cout: usize, cin: usize) -> Vec<f32> {
    let mut u = Vec::new();
    pack_into(&mut u, cout, cin, forward_taps(w, cin));
    u
}

/// The taps of the forward kernel `w [Cout, Cin, 5]`.
fn forward_taps(w: &[f32], cin: usize) -> impl Fn(usize, usize) -> [f32; K] + Sync + '_ {
    move |o, i| std::array::from_fn(|kk| w[(o * cin + i) * K + kk])
}

/// Tiles per panel: the panel's transformed input (`ins` × tiles × 8 floats) stays in L2 while
/// every output tile passes over it. A multiple of [`GROUP`].
fn panel_tiles(ins: usize) -> usize {
    (6144 / ins).clamp(GROUP, 16 * GROUP) / GROUP * GROUP
}

/// How the transformed input `V` of `ins` channels is laid out.
#[derive(Clone, Copy)]
enum Layout {
    /// By groups of [`GROUP`] tiles, `[group][i][tile][8]`: a register tile of the products
    /// reads one contiguous block.
    Groups,
    /// `[i][tile][8]`: the kernel gradient runs along each channel's tiles.
    Channels,
}

/// Runs `f` on the transformed input of `x [ins, B, L]` laid out as `layout`, in this thread's
/// reusable buffer, computed on all threads.
fn with_transformed<R>(x: &[f32], ins: usize, s: Shape, layout: Layout, f: impl FnOnce(&[f32]) -> R) -> R {
    let Some(isa) = Isa::detect() else { unreachable!("`applies` checked the instruction set") };
    let (n, tiles) = (s.n(), s.n() / TILE);
    super::with_scratch(&TRANSFORMED, |v| {
        // Every element is written below.
        v.resize(ins * tiles * ALPHA, 0.0);
        let threads = super::threads();
        match layout {
            // One task per thread, each a run of groups: every channel's inputs then read in one
            // sequential run.
            Layout::Groups => {
                let per = tiles.div_ceil(GROUP).div_ceil(threads) * GROUP;
                v.par_chunks_mut(per * ins * ALPHA).enumerate().for_each(|(task, vt)| {
                    simd::input_transform(isa, x, vt, task * per, GROUP, ins, s);
                });
            }
            Layout::Channels => {
                let per = ins.div_ceil(threads);
                v.par_chunks_mut(per * tiles * ALPHA).enumerate().for_each(|(task, vt)| {
                    let chans = vt.len() / (tiles * ALPHA);
                    simd::input_transform(isa, &x[task * per * n..][..chans * n], vt, 0, tiles, chans, s);
                });
            }
        }
        f(v)
    })
}

/// The block of the group of tiles `[c0, c0 + count)` in the transformed input of `ins` channels
/// laid out by [`Layout::Groups`].
fn group_block(v: &[f32], c0: usize, count: usize, ins: usize) -> &[f32] {
    &v[c0 * ins * ALPHA..][..count * ins * ALPHA]
}

/// `y [outs, N] += conv(x [ins, B, L])` on packed kernels `u` (see [`pack_into`]).
fn correlate(x: &[f32], u: &[f32], y: &mut [f32], outs: usize, ins: usize, s: Shape) {
    let Some(isa) = Isa::detect() else { unreachable!("`applies` checked the instruction set") };
    let (n, tiles) = (s.n(), s.n() / TILE);
    let tile_len = ins * ROWS * ALPHA;
    assert!(x.len() == ins * n && y.len() >= outs * n && u.len() == outs.div_ceil(ROWS) * tile_len);
    with_transformed(x, ins, s, Layout::Groups, |v| {
        let panel = panel_tiles(ins);
        // The output rows of the tiles from `t0` on.
        let run = |t0: usize, rows: &mut [f32]| {
            for p0 in (0..tiles).step_by(panel) {
                let p1 = (p0 + panel).min(tiles);
                for (t, tile_rows) in rows.chunks_mut(ROWS * n).enumerate() {
                    let valid = tile_rows.len() / n;
                    let ut = &u[(t0 + t) * tile_len..][..tile_len];
                    for c0 in (p0..p1).step_by(GROUP) {
                        let count = (p1 - c0).min(GROUP);
                        let vg = group_block(v, c0, count, ins);
                        simd::product_tile(isa, vg, ut, tile_rows, valid, c0, count, ins, n);
                    }
                }
            }
        };
        super::over_tiles(&mut y[..outs * n], outs.div_ceil(ROWS), ROWS * n, run);
    });
}

/// `y [Cout, N] += conv(x [Cin, B, L], w [Cout, Cin, 5])` (y holds the bias), with `w` already
/// packed by [`pack_forward`] when given.
pub(super) fn forward(x: &[f32], w: &[f32], packed: Option<&[f32]>, y: &mut [f32], d: Dims, p: usize) {
    let s = Shape::of(&d, p);
    match packed {
        Some(u) => correlate(x, u, y, d.cout, d.cin, s),
        None => with_packed(d.cout, d.cin, forward_taps(w, d.cin), |u| correlate(x, u, y, d.cout, d.cin, s)),
    }
}

/// `dx [Cin, N] += convᵀ(dy [Cout, N])`: the correlation of `dy` with the kernel transposed and
/// flipped, `w'[i, o, kk] = w[o, i, 4 − kk]`.
pub(super) fn backward_input(w: &[f32], dy: &[f32], dx: &mut [f32], d: Dims, p: usize) {
    let cin = d.cin;
    let flipped = |i: usize, o: usize| std::array::from_fn(|kk| w[(o * cin + i) * K + (K - 1 - kk)]);
    with_packed(cin, d.cout, flipped, |u| correlate(dy, u, dx, cin, d.cout, Shape::of(&d, p)));
}

/// `dw [Cout, Cin, 5] = Σ_n dy[o, n] · x[i, n + kk − p]` (overwrites `dw`): in the transformed
/// domain `dU[o, i] = Σ_tiles (A · dy_tile[o]) ⊙ V[i, tile]`, then `dw[o, i] = Gᵀ dU[o, i]`.
pub(super) fn backward_weight(x: &[f32], dy: &[f32], dw: &mut [f32], d: Dims, p: usize) {
    let Some(isa) = Isa::detect() else { unreachable!("`applies` checked the instruction set") };
    let s = Shape::of(&d, p);
    let (cin, cout, n, tiles) = (d.cin, d.cout, s.n(), s.n() / TILE);
    assert!(dw.len() == cout * cin * K && dy.len() == cout * n, "winograd conv: gradient sizes");
    with_transformed(x, cin, s, Layout::Channels, |v| {
        super::with_scratch(&TRANSFORMED_DY, |dm| {
            // Rows up to a whole register tile: the kernel loads all of its rows (the extra ones
            // zero, their sums never stored).
            dm.resize(cout.div_ceil(ROWS) * ROWS * tiles * ALPHA, 0.0);
            dm[cout * tiles * ALPHA..].fill(0.0);
            dm[..cout * tiles * ALPHA]
                .par_chunks_mut(tiles * ALPHA)
                .with_min_len(super::min_len(cout))
                .enumerate()
                .for_each(|(o, dmo)| {
                    simd::output_transform_adjoint(isa, &dy[o * n..][..n], dmo);
                });
            let panel = panel_tiles(cin);
            // The kernel gradient of the output tiles from `t0` on (`rows`: their rows of dw),
            // blocked like the forward: a panel's transformed inputs stay in L2 while every
            // output tile passes over them.
            let run = |t0: usize, rows: &mut [f32]| {
                super::with_scratch(&GRAD, |du| {
                    // Whole register tiles: the kernel stores all of its rows.
                    du.clear();
                    du.resize(rows.len().div_ceil(ROWS * cin * K) * ROWS * cin * ALPHA, 0.0);
                    for p0 in (0..tiles).step_by(panel) {
                        let p1 = (p0 + panel).min(tiles);
                        for (t, dut) in du.chunks_mut(ROWS * cin * ALPHA).enumerate() {
                            for i0 in (0..cin).step_by(GRAD_INS) {
                                let ins = (cin - i0).min(GRAD_INS);
                                let block = simd::GradBlock { v, dm, o0: (t0 + t) * ROWS, i0, p0, p1, tiles, cin };
                                simd::grad_tile(isa, &block, ins, dut);
                            }
                        }
                    }
                    simd::kernel_transform_adjoint(isa, &du[..rows.len() / K * ALPHA], rows);
                })
            };
            super::over_tiles(dw, cout.div_ceil(ROWS), ROWS * cin * K, run);
        })
    });
}

/// The AVX-512 and AVX2 kernels. Every access is inside its slice: the callers keep whole tiles
/// (`L` a multiple of 16, so a group of tiles is a multiple of 4 and never leaves `N`), and the
/// input transform reads the two end tiles of a sample from a copy with the zeros.
// Index loops over the register tiles read as the tiles are drawn (rows × vectors).
#[allow(unsafe_code, clippy::too_many_arguments, clippy::needless_range_loop)]
mod simd {
    use super::{ALPHA, GRAD_INS, GROUP, K, ROWS, Shape, TILE, transforms};
    use crate::kernels::Isa;
    #[cfg(target_arch = "x86_64")]
    use std::arch::x86_64::*;

    /// The transformed inputs of the tiles `[c0, c0 + count)` (whole groups of `group` tiles
    /// from `c0` on) into their groups' blocks `vt [group][i][tile][8]` (see
    /// [`super::with_transformed`]): `V[i, c] = Bᵀ · (tile c's 8 inputs)` for every channel `i`
    /// of `x [ins, B, L]`, zero outside each sample (tile t of a sample reads
    /// `x[i, b, 4t − 2 ..][..8]`).
    pub(super) fn input_transform(isa: Isa, x: &[f32], vt: &mut [f32], c0: usize, group: usize, ins: usize, s: Shape) {
        let count = vt.len() / (ins * ALPHA);
        assert!(s.p == 2 && s.l.is_multiple_of(16) && x.len() == ins * s.n() && vt.len() == ins * count * ALPHA);
        assert!(group > 0 && c0.is_multiple_of(group) && (c0 + count) * TILE <= s.n());
        let _ = isa;
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `isa` proves AVX2 + FMA; the inner tiles 1 ≤ t < L/4 − 1 read inside their
        // sample's row, the two end tiles a copy with the zeros; every write is inside `vt`.
        unsafe {
            input_transform_avx2(x, vt, c0, count, group, ins, s)
        }
        #[cfg(not(target_arch = "x86_64"))]
        unreachable!("the Winograd kernels run on x86-64 only");
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn input_transform_avx2(
        x: &[f32],
        vt: &mut [f32],
        c0: usize,
        count: usize,
        group: usize,
        ins: usize,
        s: Shape,
    ) {
        let bt = &transforms().bt;
        let mut col = [_mm256_setzero_ps(); ALPHA];
        for (q, c) in col.iter_mut().enumerate() {
            let v: [f32; ALPHA] = std::array::from_fn(|xi| bt[xi][q]);
            *c = unsafe { _mm256_loadu_ps(v.as_ptr()) };
        }
        let transform = |src: *const f32, dst: *mut f32| {
            let mut acc = unsafe { _mm256_mul_ps(_mm256_broadcast_ss(&*src), col[0]) };
            for q in 1..ALPHA {
                acc = unsafe { _mm256_fmadd_ps(_mm256_broadcast_ss(&*src.add(q)), col[q], acc) };
            }
            unsafe { _mm256_storeu_ps(dst, acc) };
        };
        let (l, per, n) = (s.l, s.l / TILE, s.n());
        let mut edge = [0f32; ALPHA];
        for i in 0..ins {
            let xi = &x[i * n..][..n];
            let (mut b, mut t) = (c0 / per, c0 % per);
            for g0 in (0..count).step_by(group) {
                let in_group = (count - g0).min(group);
                let out = &mut vt[(g0 * ins + i * in_group) * ALPHA..][..in_group * ALPHA];
                for dst in out.chunks_exact_mut(ALPHA) {
                    if t == per {
                        (b, t) = (b + 1, 0);
                    }
                    let xs = &xi[b * l..][..l];
                    if t == 0 {
                        edge[..2].fill(0.0);
                        edge[2..].copy_from_slice(&xs[..ALPHA - 2]);
                        transform(edge.as_ptr(), dst.as_mut_ptr());
                    } else if t == per - 1 {
                        edge[..ALPHA - 2].copy_from_slice(&xs[l - (ALPHA - 2)..]);
                        edge[ALPHA - 2..].fill(0.0);
                        transform(edge.as_ptr(), dst.as_mut_ptr());
                    } else {
                        transform(xs[TILE * t - 2..][..ALPHA].as_ptr(), dst.as_mut_ptr());
                    }
                    t += 1;
                }
            }
        }
    }

    /// `u [j][8] = G · taps[j]` for every kernel row.
    pub(super) fn kernel_transform(isa: Isa, taps: &[[f32; K]], u: &mut [f32]) {
        assert_eq!(u.len(), taps.len() * ALPHA);
        let _ = isa;
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `isa` proves AVX2 + FMA; row j writes u[8j..][..8].
        unsafe {
            kernel_transform_avx2(taps, u)
        }
        #[cfg(not(target_arch = "x86_64"))]
        unreachable!("the Winograd kernels run on x86-64 only");
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn kernel_transform_avx2(taps: &[[f32; K]], u: &mut [f32]) {
        let g = &transforms().g;
        let mut col = [_mm256_setzero_ps(); K];
        for (k, c) in col.iter_mut().enumerate() {
            let v: [f32; ALPHA] = std::array::from_fn(|xi| g[xi][k]);
            *c = unsafe { _mm256_loadu_ps(v.as_ptr()) };
        }
        for (w, dst) in taps.iter().zip(u.chunks_exact_mut(ALPHA)) {
            let mut acc = _mm256_mul_ps(_mm256_set1_ps(w[0]), col[0]);
            for k in 1..K {
                acc = _mm256_fmadd_ps(_mm256_set1_ps(w[k]), col[k], acc);
            }
            unsafe { _mm256_storeu_ps(dst.as_mut_ptr(), acc) };
        }
    }

    /// `dw [j][5] = Gᵀ · du [j][8]` for every kernel row: the adjoint of [`kernel_transform`].
    pub(super) fn kernel_transform_adjoint(isa: Isa, du: &[f32], dw: &mut [f32]) {
        assert_eq!(du.len() / ALPHA, dw.len() / K);
        assert!(du.len().is_multiple_of(ALPHA) && dw.len().is_multiple_of(K));
        let _ = isa;
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `isa` proves AVX2 + FMA; row j reads du[8j..][..8].
        unsafe {
            kernel_adjoint_avx2(du, dw)
        }
        #[cfg(not(target_arch = "x86_64"))]
        unreachable!("the Winograd kernels run on x86-64 only");
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn kernel_adjoint_avx2(du: &[f32], dw: &mut [f32]) {
        let g = &transforms().g;
        let mut row = [_mm256_setzero_ps(); ALPHA];
        for (xi, r) in row.iter_mut().enumerate() {
            let v: [f32; ALPHA] = std::array::from_fn(|k| if k < K { g[xi][k] } else { 0.0 });
            *r = unsafe { _mm256_loadu_ps(v.as_ptr()) };
        }
        let mut out = [0f32; ALPHA];
        for (u, dst) in du.chunks_exact(ALPHA).zip(dw.chunks_exact_mut(K)) {
            let mut acc = _mm256_mul_ps(_mm256_set1_ps(u[0]), row[0]);
            for xi in 1..ALPHA {
                acc = _mm256_fmadd_ps(_mm256_set1_ps(u[xi]), row[xi], acc);
            }
            unsafe { _mm256_storeu_ps(out.as_mut_ptr(), acc) };
            dst.copy_from_slice(&out[..K]);
        }
    }

    /// `dm [tile][8] = A · dy[tile's 4 outputs]` for one output channel's row `dy [N]`: the
    /// adjoint of the output transform.
    pub(super) fn output_transform_adjoint(isa: Isa, dy: &[f32], dm: &mut [f32]) {
        assert!(dy.len().is_multiple_of(TILE) && dm.len() == dy.len() / TILE * ALPHA);
        let _ = isa;
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `isa` proves AVX2 + FMA; tile c reads dy[4c..][..4], writes dm[8c..][..8].
        unsafe {
            output_adjoint_avx2(dy, dm)
        }
        #[cfg(not(target_arch = "x86_64"))]
        unreachable!("the Winograd kernels run on x86-64 only");
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn output_adjoint_avx2(dy: &[f32], dm: &mut [f32]) {
        let a = &transforms().a;
        let mut col = [_mm256_setzero_ps(); TILE];
        for (r, c) in col.iter_mut().enumerate() {
            let v: [f32; ALPHA] = std::array::from_fn(|xi| a[xi][r]);
            *c = unsafe { _mm256_loadu_ps(v.as_ptr()) };
        }
        let (src, out) = (dy.as_ptr(), dm.as_mut_ptr());
        for c in 0..dy.len() / TILE {
            let g = unsafe { src.add(TILE * c) };
            let mut acc = unsafe { _mm256_mul_ps(_mm256_broadcast_ss(&*g), col[0]) };
            for r in 1..TILE {
                acc = unsafe { _mm256_fmadd_ps(_mm256_broadcast_ss(&*g.add(r)), col[r], acc) };
            }
            unsafe { _mm256_storeu_ps(out.add(ALPHA * c), acc) };
        }
    }

    /// One register tile of the products: rows `[0, valid)` of `rows [valid, N]` gain the
    /// output-transformed `Σ_i U[row, i] ⊙ V[i, c]` of the tiles `[c0, c0 + count)`, whose
    /// transformed inputs are the block `vg [i][count][8]`.
    pub(super) fn product_tile(
        isa: Isa,
        vg: &[f32],
        ut: &[f32],
        rows: &mut [f32],
        valid: usize,
        c0: usize,
        count: usize,
        ins: usize,
        n: usize,
    ) {
        let tiles = n / TILE;
        assert!(n.is_multiple_of(16) && vg.len() == ins * count * ALPHA && ut.len() == ins * ROWS * ALPHA);
        assert!((1..=ROWS).contains(&valid) && rows.len() >= valid * n && (1..=GROUP).contains(&count));
        assert!(c0.is_multiple_of(4) && count.is_multiple_of(4) && c0 + count <= tiles);
        let b = Block { vg, count, ins, n };
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `isa` proves the instruction set; the assertions bound every access: tile j of
        // input i is vg[(i·count + j)·8 ..][..8], its outputs rows[r·N + 4(c0 + j) ..][..4].
        unsafe {
            if !isa.avx512() {
                for j in (0..count).step_by(3) {
                    match (count - j).min(3) {
                        3 => product_avx2::<3>(&b, ut, rows, valid, c0, j),
                        2 => product_avx2::<2>(&b, ut, rows, valid, c0, j),
                        _ => product_avx2::<1>(&b, ut, rows, valid, c0, j),
                    }
                }
                return;
            }
            match count / 2 {
                6 => product_avx512::<6>(&b, ut, rows, valid, c0),
                4 => product_avx512::<4>(&b, ut, rows, valid, c0),
                _ => product_avx512::<2>(&b, ut, rows, valid, c0),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        unreachable!("the Winograd kernels run on x86-64 only");
    }

    /// A group's block of transformed inputs (see [`product_tile`]).
    struct Block<'a> {
        vg: &'a [f32],
        count: usize,
        ins: usize,
        n: usize,
    }

    /// [`product_tile`] on `V` vectors of two tiles (V even); the output transform of four tiles
    /// is 8 two-source permutes and FMAs on the accumulators of two vectors.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512dq")]
    unsafe fn product_avx512<const V: usize>(b: &Block, ut: &[f32], rows: &mut [f32], valid: usize, c0: usize) {
        let Block { vg, count, ins, n } = *b;
        let mut acc = [[_mm512_setzero_ps(); V]; ROWS];
        let (vp, wp) = (vg.as_ptr(), ut.as_ptr());
        for i in 0..ins {
            let xr = unsafe { vp.add(i * count * ALPHA) };
            let mut xv = [_mm512_setzero_ps(); V];
            for (j, x) in xv.iter_mut().enumerate() {
                *x = unsafe { _mm512_loadu_ps(xr.add(2 * ALPHA * j)) };
            }
            for (r, acc_r) in acc.iter_mut().enumerate() {
                let w = unsafe { _mm512_broadcast_f32x8(_mm256_loadu_ps(wp.add((i * ROWS + r) * ALPHA))) };
                for j in 0..V {
                    acc_r[j] = _mm512_fmadd_ps(w, xv[j], acc_r[j]);
                }
            }
        }
        // Output lane ℓ of four tiles is tile ℓ/4's output ℓ%4: Σ_ξ a[ξ][ℓ%4] · M[ℓ/4][ξ].
        let a = &transforms().a;
        let mut idx = [_mm512_setzero_si512(); ALPHA];
        let mut coef = [_mm512_setzero_ps(); ALPHA];
        for xi in 0..ALPHA {
            let ix: [i32; 16] = std::array::from_fn(|l| (l / TILE * ALPHA + xi) as i32);
            let cf: [f32; 16] = std::array::from_fn(|l| a[xi][l % TILE]);
            idx[xi] = unsafe { _mm512_loadu_si512(ix.as_ptr().cast()) };
            coef[xi] = unsafe { _mm512_loadu_ps(cf.as_ptr()) };
        }
        let y = rows.as_mut_ptr();
        for (r, acc_r) in acc.iter().enumerate().take(valid) {
            for j in (0..V).step_by(2) {
                let mut out = _mm512_mul_ps(_mm512_permutex2var_ps(acc_r[j], idx[0], acc_r[j + 1]), coef[0]);
                for xi in 1..ALPHA {
                    out = _mm512_fmadd_ps(_mm512_permutex2var_ps(acc_r[j], idx[xi], acc_r[j + 1]), coef[xi], out);
                }
                // SAFETY: row r < valid, tiles c0 + 2j .. + 4 inside the row.
                let yp = unsafe { y.add(r * n + TILE * (c0 + 2 * j)) };
                unsafe { _mm512_storeu_ps(yp, _mm512_add_ps(_mm512_loadu_ps(yp), out)) };
            }
        }
    }

    /// [`product_tile`] on `V` vectors of one tile, the tiles from `j0` on of the block.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn product_avx2<const V: usize>(
        b: &Block,
        ut: &[f32],
        rows: &mut [f32],
        valid: usize,
        c0: usize,
        j0: usize,
    ) {
        let Block { vg, count, ins, n } = *b;
        let mut acc = [[_mm256_setzero_ps(); V]; ROWS];
        let (vp, wp) = (vg.as_ptr(), ut.as_ptr());
        for i in 0..ins {
            let xr = unsafe { vp.add((i * count + j0) * ALPHA) };
            let mut xv = [_mm256_setzero_ps(); V];
            for (j, x) in xv.iter_mut().enumerate() {
                *x = unsafe { _mm256_loadu_ps(xr.add(ALPHA * j)) };
            }
            for (r, acc_r) in acc.iter_mut().enumerate() {
                let w = unsafe { _mm256_loadu_ps(wp.add((i * ROWS + r) * ALPHA)) };
                for j in 0..V {
                    acc_r[j] = _mm256_fmadd_ps(w, xv[j], acc_r[j]);
                }
            }
        }
        let a = &transforms().a;
        let mut coef = [_mm_setzero_ps(); ALPHA];
        for (xi, c) in coef.iter_mut().enumerate() {
            *c = unsafe { _mm_loadu_ps(a[xi].as_ptr()) };
        }
        let y = rows.as_mut_ptr();
        for (r, acc_r) in acc.iter().enumerate().take(valid) {
            for j in 0..V {
                let mut m = [0f32; ALPHA];
                unsafe { _mm256_storeu_ps(m.as_mut_ptr(), acc_r[j]) };
                let mut out = _mm_mul_ps(_mm_set1_ps(m[0]), coef[0]);
                for xi in 1..ALPHA {
                    out = _mm_fmadd_ps(_mm_set1_ps(m[xi]), coef[xi], out);
                }
                // SAFETY: row r < valid, tile c0 + j0 + j inside the row.
                let yp = unsafe { y.add(r * n + TILE * (c0 + j0 + j)) };
                unsafe { _mm_storeu_ps(yp, _mm_add_ps(_mm_loadu_ps(yp), out)) };
            }
        }
    }

    /// What a block of the kernel gradient reads: the transformed input `v [Cin][tile][8]` and output gradient `dm [Cout][tile][8]` (rows padded to a
    /// whole register tile), for the outputs
    /// `[o0, o0 + valid)`, the inputs from `i0` on and the tiles `[p0, p1)`.
    pub(super) struct GradBlock<'a> {
        pub(super) v: &'a [f32],
        pub(super) dm: &'a [f32],
        pub(super) o0: usize,
        pub(super) i0: usize,
        pub(super) p0: usize,
        pub(super) p1: usize,
        pub(super) tiles: usize,
        pub(super) cin: usize,
    }

    /// `du [4][cin][8] += Σ_{c ∈ [p0, p1)} dm[o0 + r, c] ⊙ V[i, c]` for the inputs
    /// `[i0, i0 + ins)`.
    pub(super) fn grad_tile(isa: Isa, g: &GradBlock, ins: usize, du: &mut [f32]) {
        let GradBlock { v, dm, o0, i0, p0, p1, tiles, cin } = *g;
        assert!(v.len() == cin * tiles * ALPHA && dm.len() >= (o0 + ROWS) * tiles * ALPHA);
        assert!(du.len() == ROWS * cin * ALPHA && (1..=GRAD_INS).contains(&ins));
        assert!(i0 + ins <= cin && p0.is_multiple_of(2) && p1.is_multiple_of(2) && p0 < p1 && p1 <= tiles);
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `isa` proves the instruction set; the assertions bound every access.
        unsafe {
            if !isa.avx512() {
                for j in (0..ins).step_by(2) {
                    match (ins - j).min(2) {
                        2 => grad_avx2::<2>(g, i0 + j, du),
                        _ => grad_avx2::<1>(g, i0 + j, du),
                    }
                }
                return;
            }
            match ins {
                6 => grad_avx512::<6>(g, du),
                5 => grad_avx512::<5>(g, du),
                4 => grad_avx512::<4>(g, du),
                3 => grad_avx512::<3>(g, du),
                2 => grad_avx512::<2>(g, du),
                _ => grad_avx512::<1>(g, du),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        unreachable!("the Winograd kernels run on x86-64 only");
    }

    /// [`grad_tile`] on `I` inputs, two tiles a vector; the halves are summed at the end.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512dq")]
    unsafe fn grad_avx512<const I: usize>(g: &GradBlock, du: &mut [f32]) {
        let GradBlock { v, dm, o0, i0, p0, p1, tiles, .. } = *g;
        let mut acc = [[_mm512_setzero_ps(); I]; ROWS];
        let (vp, dp) = (unsafe { v.as_ptr().add((i0 * tiles + p0) * ALPHA) }, unsafe {
            dm.as_ptr().add((o0 * tiles + p0) * ALPHA)
        });
        let stride = tiles * ALPHA;
        for c in (0..p1 - p0).step_by(2) {
            let mut gv = [_mm512_setzero_ps(); ROWS];
            for (r, x) in gv.iter_mut().enumerate() {
                *x = unsafe { _mm512_loadu_ps(dp.add(r * stride + c * ALPHA)) };
            }
            for j in 0..I {
                let x = unsafe { _mm512_loadu_ps(vp.add(j * stride + c * ALPHA)) };
                for r in 0..ROWS {
                    acc[r][j] = _mm512_fmadd_ps(gv[r], x, acc[r][j]);
                }
            }
        }
        let cin = g.cin;
        let d = du.as_mut_ptr();
        for (r, acc_r) in acc.iter().enumerate() {
            for (j, a) in acc_r.iter().enumerate() {
                let sum = _mm256_add_ps(_mm512_castps512_ps256(*a), _mm512_extractf32x8_ps::<1>(*a));
                let dst = unsafe { d.add((r * cin + i0 + j) * ALPHA) };
                unsafe { _mm256_storeu_ps(dst, _mm256_add_ps(_mm256_loadu_ps(dst), sum)) };
            }
        }
    }

    /// [`grad_tile`] on `I` inputs from `i0` on (at most 2: 4 × 2 accumulators of the 16
    /// registers), one tile a vector.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn grad_avx2<const I: usize>(g: &GradBlock, i0: usize, du: &mut [f32]) {
        let GradBlock { v, dm, o0, p0, p1, tiles, cin, .. } = *g;
        let mut acc = [[_mm256_setzero_ps(); I]; ROWS];
        let (vp, dp) = (unsafe { v.as_ptr().add((i0 * tiles + p0) * ALPHA) }, unsafe {
            dm.as_ptr().add((o0 * tiles + p0) * ALPHA)
        });
        let stride = tiles * ALPHA;
        for c in 0..p1 - p0 {
            let mut gv = [_mm256_setzero_ps(); ROWS];
            for (r, x) in gv.iter_mut().enumerate() {
                *x = unsafe { _mm256_loadu_ps(dp.add(r * stride + c * ALPHA)) };
            }
            for j in 0..I {
                let x = unsafe { _mm256_loadu_ps(vp.add(j * stride + c * ALPHA)) };
                for r in 0..ROWS {
                    acc[r][j] = _mm256_fmadd_ps(gv[r], x, acc[r][j]);
                }
            }
        }
        let d = du.as_mut_ptr();
        for (r, acc_r) in acc.iter().enumerate() {
            for (j, a) in acc_r.iter().enumerate() {
                let dst = unsafe { d.add((r * cin + i0 + j) * ALPHA) };
                unsafe { _mm256_storeu_ps(dst, _mm256_add_ps(_mm256_loadu_ps(dst), *a)) };
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The transforms compute a tile's correlation: `Aᵀ [(G w) ⊙ (Bᵀ d)] = Σ_k w[k] d[r + k]`.
    #[test]
    fn the_transforms_compute_a_tiles_correlation() {
        let t = transforms();
        let mut s = 12345u64;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 33) as f64 / (1u64 << 31) as f64) * 2.0 - 1.0
        };
        for _ in 0..100 {
            let d: [f64; ALPHA] = std::array::from_fn(|_| rnd());
            let w: [f64; K] = std::array::from_fn(|_| rnd());
            let m: Vec<f64> = (0..ALPHA)
                .map(|xi| {
                    let u: f64 = (0..K).map(|k| f64::from(t.g[xi][k]) * w[k]).sum();
                    let v: f64 = (0..ALPHA).map(|q| f64::from(t.bt[xi][q]) * d[q]).sum();
                    u * v
                })
                .collect();
            for r in 0..TILE {
                let y: f64 = (0..ALPHA).map(|xi| f64::from(t.a[xi][r]) * m[xi]).sum();
                let direct: f64 = (0..K).map(|k| w[k] * d[r + k]).sum();
                assert!((y - direct).abs() < 1e-6, "output {r}: {y} against {direct}");
            }
        }
    }
}
