//! Banded symmetric positive-definite solves (Cholesky), for GPMP's block-tridiagonal normal
//! equations.

/// Lower band width including the diagonal: a GPMP factor couples two consecutive 4D states.
pub(crate) const W: usize = 8;

/// A symmetric matrix stored by its lower band: `band[i][k] = A[i][i − k]`.
#[derive(Clone, Debug)]
pub(crate) struct Banded {
    pub band: Vec<[f64; W]>,
}

impl Banded {
    pub fn zeros(n: usize) -> Self {
        Self { band: vec![[0.0; W]; n] }
    }

    /// Adds `v` at `(i, j)` (and, implicitly, `(j, i)`); `|i − j| < W`.
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let (r, c) = if i >= j { (i, j) } else { (j, i) };
        self.band[r][r - c] += v;
    }

    /// Solves `A x = b` in place by banded Cholesky; `None` if `A` is not positive definite.
    pub fn solve(&self, b: &mut [f64]) -> Option<()> {
        let n = self.band.len();
        let mut l = self.band.clone();
        for i in 0..n {
            for k in (0..W).rev() {
                if k > i {
                    continue;
                }
                let j = i - k;
                let mut s = l[i][k];
                // Σ_m L[i][m] L[j][m] over m < j within both bands.
                for m in i.saturating_sub(W - 1)..j {
                    s -= l[i][i - m] * l[j][j - m];
                }
                if k == 0 {
                    if s.is_nan() || s <= 0.0 {
                        return None;
                    }
                    l[i][0] = s.sqrt();
                } else {
                    l[i][k] = s / l[j][0];
                }
            }
        }
        // L y = b, then Lᵀ x = y.
        for i in 0..n {
            let mut s = b[i];
            for m in i.saturating_sub(W - 1)..i {
                s -= l[i][i - m] * b[m];
            }
            b[i] = s / l[i][0];
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for r in i + 1..(i + W).min(n) {
                s -= l[r][r - i] * b[r];
            }
            b[i] = s / l[i][0];
        }
        Some(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::needless_range_loop)]
    fn matches_a_dense_solve() {
        let n = 20;
        let mut a = Banded::zeros(n);
        let mut dense = vec![vec![0.0; n]; n];
        for i in 0..n {
            for j in i.saturating_sub(W - 1)..=i {
                let v = if i == j { 10.0 + i as f64 } else { ((i * 7 + j * 3) % 5) as f64 * 0.3 - 0.6 };
                a.add(i, j, v);
                dense[i][j] = v;
                dense[j][i] = v;
            }
        }
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b: Vec<f64> = (0..n).map(|i| (0..n).map(|j| dense[i][j] * x[j]).sum()).collect();
        a.solve(&mut b).unwrap();
        assert!(b.iter().zip(&x).all(|(u, v)| (u - v).abs() < 1e-12));
        let mut neg = Banded::zeros(2);
        neg.add(0, 0, -1.0);
        assert!(neg.solve(&mut [1.0, 1.0]).is_none());
    }
}
