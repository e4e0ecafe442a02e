//! The DDPM noise schedule: MPD's "exponential" β schedule with T = 25 and the quantities of
//! ε-prediction sampling (posterior mean coefficients, fixed-small posterior variance).

use crate::DiffusionError;
use serde::{Deserialize, Serialize};

/// Largest β. The formula gives β_{T−1} = 1 exactly (so ᾱ_{T−1} = 0 and 1/√ᾱ is infinite); the
/// reference computes it in f32, where it rounds below 1 and leaves α_{T−1} ≈ 6e-8. We clamp to the
/// same value, so every 1/√ᾱ is finite.
pub const MAX_BETA: f64 = 1.0 - 6e-8;

/// Noise schedule parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScheduleConfig {
    /// Number of diffusion steps T.
    pub steps: usize,
    /// β_0.
    pub beta_start: f64,
    /// The β range: β_{T−1} = beta_start · ratio (before clamping to [`MAX_BETA`]).
    pub ratio: f64,
}

impl Default for ScheduleConfig {
    fn default() -> Self {
        Self { steps: 25, beta_start: 1e-4, ratio: 1e4 }
    }
}

/// The most diffusion steps a configuration may ask for (MPD uses 25; the error message spells it
/// out): a bound on what a corrupt `model.json` can make the sampler do.
const MAX_STEPS: usize = 10_000;

impl ScheduleConfig {
    /// Checks that every β is a probability: 1 to 10 000 steps, `beta_start` in (0, 1)
    /// and a positive, finite `ratio`.
    pub fn validate(&self) -> Result<(), DiffusionError> {
        if self.steps == 0 || self.steps > MAX_STEPS {
            return Err(DiffusionError::invalid("steps", self.steps, "1 to 10000 diffusion steps"));
        }
        if !(self.beta_start > 0.0 && self.beta_start < 1.0) {
            return Err(DiffusionError::invalid("beta_start", self.beta_start, "in (0, 1)"));
        }
        if !(self.ratio.is_finite() && self.ratio > 0.0) {
            return Err(DiffusionError::invalid("ratio", self.ratio, "positive and finite"));
        }
        Ok(())
    }
}

/// Precomputed schedule; index `t ∈ 0..T` (t = 0 is the least noisy step).
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseSchedule {
    /// β_t.
    pub betas: Vec<f64>,
    /// α_t = 1 − β_t.
    pub alphas: Vec<f64>,
    /// ᾱ_t = Π_{s ≤ t} α_s.
    pub alpha_bars: Vec<f64>,
}

impl NoiseSchedule {
    /// β_i = β_0 · ratio^{i/(T−1)} — MPD's `exp(ln(ratio) · x / T)` over `x = linspace(0, T, T)`,
    /// written so that no integer division can creep in.
    pub fn exponential(cfg: &ScheduleConfig) -> Self {
        let t = cfg.steps.max(1);
        let betas: Vec<f64> = (0..t)
            .map(|i| {
                let x = if t == 1 { 0.0 } else { i as f64 / (t - 1) as f64 };
                (cfg.beta_start * (cfg.ratio.ln() * x).exp()).min(MAX_BETA)
            })
            .collect();
        let alphas: Vec<f64> = betas.iter().map(|b| 1.0 - b).collect();
        let alpha_bars = alphas
            .iter()
            .scan(1.0, |acc, a| {
                *acc *= a;
                Some(*acc)
            })
            .collect();
        Self { betas, alphas, alpha_bars }
    }

    /// Number of steps T.
    pub fn len(&self) -> usize {
        self.betas.len()
    }

    /// Whether the schedule is empty.
    pub fn is_empty(&self) -> bool {
        self.betas.is_empty()
    }

    /// ᾱ_{t−1}, with ᾱ_{−1} = 1.
    pub fn alpha_bar_prev(&self, t: usize) -> f64 {
        if t == 0 { 1.0 } else { self.alpha_bars[t - 1] }
    }

    /// `(√ᾱ_t, √(1 − ᾱ_t))`: x_t = √ᾱ x_0 + √(1 − ᾱ) ε.
    pub fn forward_coefficients(&self, t: usize) -> (f64, f64) {
        (self.alpha_bars[t].sqrt(), (1.0 - self.alpha_bars[t]).sqrt())
    }

    /// `(1/√ᾱ_t, √(1/ᾱ_t − 1))`: x_0 = x_t / √ᾱ − √(1/ᾱ − 1) ε.
    pub fn x0_coefficients(&self, t: usize) -> (f64, f64) {
        let ab = self.alpha_bars[t];
        ((1.0 / ab).sqrt(), (1.0 / ab - 1.0).sqrt())
    }

    /// Posterior mean coefficients `(c_x0, c_xt)`: μ = c_x0 x_0 + c_xt x_t.
    pub fn posterior_mean_coefficients(&self, t: usize) -> (f64, f64) {
        let (ab, abp, b, a) = (self.alpha_bars[t], self.alpha_bar_prev(t), self.betas[t], self.alphas[t]);
        (b * abp.sqrt() / (1.0 - ab), (1.0 - abp) * a.sqrt() / (1.0 - ab))
    }

    /// One reverse step's mean from `x_t` and the predicted noise `ε̂`: x̂₀ (clamped to [-1, 1]),
    /// then the posterior mean μ — or x̂₀ itself when `noise_free` (the refinements at t = 0).
    pub fn reverse_mean(&self, t: usize, xt: f64, eps: f64, noise_free: bool) -> f64 {
        let (c1, c2) = self.x0_coefficients(t);
        let x0 = (c1 * xt - c2 * eps).clamp(-1.0, 1.0);
        if noise_free {
            return x0;
        }
        let (m0, mt) = self.posterior_mean_coefficients(t);
        m0 * x0 + mt * xt
    }

    /// Fixed-small posterior variance β̃_t = β_t (1 − ᾱ_{t−1}) / (1 − ᾱ_t) (0 at t = 0).
    pub fn posterior_variance(&self, t: usize) -> f64 {
        self.betas[t] * (1.0 - self.alpha_bar_prev(t)) / (1.0 - self.alpha_bars[t])
    }

    /// A reverse step that skips from `t` to `s < t` (`s = None`: to x₀), DDIM's family
    /// (Song et al. 2021, Eq. 12) written on the clamped x̂₀: `x_s = a · x̂₀ + b · x_t + σ z`.
    /// Returns `(a, b, σ²)` for the stochasticity `eta`: 1 is the posterior q(x_s | x_t, x̂₀)
    /// (for `s = t − 1` exactly [`Self::posterior_mean_coefficients`] and
    /// [`Self::posterior_variance`], so the full subsequence is the DDPM sampler); 0 is
    /// deterministic DDIM.
    pub fn skip_coefficients(&self, t: usize, s: Option<usize>, eta: f64) -> (f64, f64, f64) {
        let (ab, abs) = (self.alpha_bars[t], s.map_or(1.0, |s| self.alpha_bars[s]));
        // β_{t|s} = 1 − ᾱ_t / ᾱ_s; one step's is β_t itself (no rounding from the ratio).
        let (beta, alpha) =
            if s.map_or(t == 0, |s| s + 1 == t) { (self.betas[t], self.alphas[t]) } else { (1.0 - ab / abs, ab / abs) };
        let var = beta * (1.0 - abs) / (1.0 - ab);
        if eta == 1.0 {
            return (beta * abs.sqrt() / (1.0 - ab), (1.0 - abs) * alpha.sqrt() / (1.0 - ab), var);
        }
        // x_s = √ᾱ_s x̂₀ + c ε', ε' = (x_t − √ᾱ_t x̂₀)/√(1 − ᾱ_t), c = √(1 − ᾱ_s − σ²).
        let sigma2 = eta * eta * var;
        let c = (1.0 - abs - sigma2).max(0.0).sqrt() / (1.0 - ab).sqrt();
        (abs.sqrt() - c * ab.sqrt(), c, sigma2)
    }

    /// The `k` steps a few-step sampler evaluates the network at, from T − 1 down to 0: `t_i =
    /// round((T − 1) (i / (k − 1))^power)`, bunched towards t = 0 for `power > 1`, made strictly
    /// decreasing. `k = 0` or `k ≥ T`: every step (DDPM).
    pub fn subsequence(&self, k: usize, power: f64) -> Vec<usize> {
        let t_max = self.len();
        if k == 0 || k >= t_max {
            return (0..t_max).rev().collect();
        }
        if k == 1 {
            return vec![t_max - 1];
        }
        let mut ts: Vec<usize> =
            (0..k).map(|i| ((t_max - 1) as f64 * (i as f64 / (k - 1) as f64).powf(power)).round() as usize).collect();
        for i in 1..k {
            ts[i] = ts[i].max(ts[i - 1] + 1);
        }
        // Pushed up from the bottom, the top can overshoot T − 1: pull it back down.
        for i in (0..k).rev() {
            ts[i] = ts[i].min(t_max - k + i);
        }
        ts.reverse();
        ts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_hand_computed_values() {
        let s = NoiseSchedule::exponential(&ScheduleConfig::default());
        assert_eq!(s.len(), 25);
        assert!((s.betas[0] - 1e-4).abs() < 1e-18);
        // β_1 = 1e-4 · 1e4^(1/24) = 1.4677992676e-4; β_23 = 1e-4 · 1e4^(23/24) = 0.681292069.
        assert!((s.betas[1] - 1.467_799_267_622_069e-4).abs() < 1e-15);
        assert!((s.betas[23] - 0.681_292_069_057_961).abs() < 1e-12);
        assert_eq!(s.betas[24], MAX_BETA);
        // Increasing, in (0, 1).
        assert!(s.betas.windows(2).all(|w| w[1] > w[0]) && s.betas.iter().all(|&b| b > 0.0 && b < 1.0));
        // ᾱ_23 = Π_{i<24} (1 − β_i) = 0.0565681745353756; ᾱ_24 = that · 6e-8.
        assert!((s.alpha_bars[23] - 0.056_568_174_535_375_6).abs() < 1e-12);
        assert!((s.alpha_bars[24] / s.alpha_bars[23] - 6e-8).abs() < 1e-15);
        // Every 1/ᾱ is finite.
        assert!((0..25).all(|t| s.x0_coefficients(t).0.is_finite() && s.x0_coefficients(t).1.is_finite()));
        // x_0 round trip and posterior identities.
        for t in 0..25 {
            let (a, b) = s.forward_coefficients(t);
            let (c, d) = s.x0_coefficients(t);
            let (x0, eps) = (0.3, -1.2);
            let xt = a * x0 + b * eps;
            assert!((c * xt - d * eps - x0).abs() < 1e-6 * (1.0 + c), "t = {t}");
            let (m0, mt) = s.posterior_mean_coefficients(t);
            assert!(m0.is_finite() && mt.is_finite() && s.posterior_variance(t) >= 0.0);
        }
        assert_eq!(s.posterior_variance(0), 0.0);
        let (m0, mt) = s.posterior_mean_coefficients(0);
        assert!((m0 - 1.0).abs() < 1e-9 && mt == 0.0);
    }

    #[test]
    fn a_one_step_skip_is_the_posterior_and_a_long_skip_keeps_the_marginals() {
        let s = NoiseSchedule::exponential(&ScheduleConfig::default());
        for t in 0..25usize {
            let s_prev = t.checked_sub(1);
            let (a, b, v) = s.skip_coefficients(t, s_prev, 1.0);
            assert_eq!((a, b), s.posterior_mean_coefficients(t), "t = {t}");
            assert_eq!(v, s.posterior_variance(t), "t = {t}");
        }
        // q(x_s | x_t, x₀) of a skip keeps x_s's marginal: for x_t = √ᾱ_t x₀ + √(1−ᾱ_t) ε and the
        // true x₀, E[x_s] = √ᾱ_s x₀ and Var[x_s] = 1 − ᾱ_s, for every η.
        for (t, sub) in [(24, Some(12)), (20, Some(3)), (9, None), (5, Some(0))] {
            let abs = sub.map_or(1.0, |u| s.alpha_bars[u]);
            let (ab, x0) = (s.alpha_bars[t], 0.4);
            for eta in [0.0, 0.5, 1.0] {
                let (a, b, v) = s.skip_coefficients(t, sub, eta);
                let mean = a * x0 + b * ab.sqrt() * x0;
                let var = b * b * (1.0 - ab) + v;
                assert!((mean - abs.sqrt() * x0).abs() < 1e-9, "t {t} → {sub:?}, η {eta}");
                assert!((var - (1.0 - abs)).abs() < 1e-9, "t {t} → {sub:?}, η {eta}");
            }
        }
    }

    #[test]
    fn a_subsequence_runs_from_the_noisiest_step_to_zero() {
        let s = NoiseSchedule::exponential(&ScheduleConfig::default());
        assert_eq!(s.subsequence(0, 1.0), (0..25).rev().collect::<Vec<_>>());
        assert_eq!(s.subsequence(25, 2.0), (0..25).rev().collect::<Vec<_>>());
        assert_eq!(s.subsequence(5, 1.0), vec![24, 18, 12, 6, 0]);
        assert_eq!(s.subsequence(1, 1.0), vec![24]);
        for k in 2..25 {
            for power in [1.0, 1.5, 2.0, 3.0] {
                let ts = s.subsequence(k, power);
                assert_eq!(ts.len(), k, "k {k}, power {power}");
                assert_eq!((ts[0], ts[k - 1]), (24, 0), "k {k}, power {power}");
                assert!(ts.windows(2).all(|w| w[0] > w[1]), "k {k}, power {power}: {ts:?}");
            }
        }
    }

    #[test]
    fn a_schedule_without_steps_or_probabilities_is_invalid() {
        assert!(ScheduleConfig::default().validate().is_ok());
        let bad = [
            ("steps", ScheduleConfig { steps: 0, ..ScheduleConfig::default() }),
            ("beta_start", ScheduleConfig { beta_start: 1.0, ..ScheduleConfig::default() }),
            ("ratio", ScheduleConfig { ratio: f64::NAN, ..ScheduleConfig::default() }),
        ];
        for (field, cfg) in bad {
            assert!(matches!(cfg.validate(), Err(DiffusionError::InvalidConfig { field: f, .. }) if f == field));
        }
    }
}
