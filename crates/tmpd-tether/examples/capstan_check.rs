//! The capstan check (issue 20) as JSON lines: every θ ∈ {π/2, π, 2π, 3π} × μ ∈ {0, 0.1, 0.3, 0.5}
//! at 200 particles and 16 passes, the same at 4 (the fewest friction allows), then how the error
//! at θ = π, μ = 0.3 and θ = 3π, μ = 0.5 shrinks with particles and passes per substep:
//! `cargo run --release -p tmpd-tether --example capstan_check > docs/results/capstan-check/check.jsonl`.
use std::f64::consts::PI;
use tmpd_tether::{CableConfig, capstan_check};

fn main() -> Result<(), tmpd_tether::TetherError> {
    let run = |theta: f64, mu: f64, particles: usize, iterations: usize| -> Result<(), tmpd_tether::TetherError> {
        let cfg = CableConfig { particles, iterations, speed: 0.05, ..CableConfig::default() };
        let c = capstan_check(mu, theta, 10.0, &cfg)?;
        println!("{}", serde_json::to_string(&c).unwrap_or_default());
        Ok(())
    };
    for iterations in [16, 4] {
        for theta in [0.5 * PI, PI, 2.0 * PI, 3.0 * PI] {
            for mu in [0.0, 0.1, 0.3, 0.5] {
                run(theta, mu, 200, iterations)?;
            }
        }
    }
    for (theta, mu) in [(PI, 0.3), (3.0 * PI, 0.5)] {
        for particles in [100, 200, 400] {
            for iterations in [4, 8, 16, 32] {
                run(theta, mu, particles, iterations)?;
            }
        }
    }
    Ok(())
}
