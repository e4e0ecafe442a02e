//! The capstan check (issue 20): a cable wrapped θ round one circle, its base held at a set
//! tension, pulled at the robot end; with Coulomb friction μ the robot end's tension while the
//! cable slides should be `e^{μθ}` times the base's (the capstan equation, exact for a
//! frictional, massless, inextensible cable on a convex obstacle).

use crate::{Cable, CableConfig, TetherError};
use serde::Serialize;
use tmpd_geom::{Bounds, Obstacle, Scene, Vec2};

/// One run of the check.
#[derive(Clone, Debug, Serialize)]
pub struct CapstanCheck {
    /// Friction coefficient.
    pub mu: f64,
    /// Wrap angle (rad).
    pub theta: f64,
    /// `e^{μθ}`.
    pub predicted: f64,
    /// Simulated `T_robot / T_base` while sliding (the mean over the second half of the pull).
    pub measured: f64,
    /// `measured / predicted − 1`.
    pub error: f64,
    /// Particles of the cable.
    pub particles: usize,
    /// Constraint passes per substep.
    pub iterations: usize,
    /// Robot speed (m/s) and the base's set tension (N).
    pub speed: f64,
    /// See `speed`.
    pub base_tension: f64,
    /// Substep (s).
    pub substep: f64,
}

/// Radius of the post the cable wraps.
const POST: f64 = 0.2;
/// Length of each straight leg (m), and how far the robot pulls (m).
const LEG: f64 = 0.5;
const PULL: f64 = 0.2;

/// Wraps a cable θ (radians) round a post of radius 0.2, holds the base at `base_tension` and
/// pulls the robot end 0.2 m along its leg at `cfg.speed` with friction `mu`; no drag (`damping`
/// 0), a fixed length (no winch), the cable sliding from the start. The particles have unit
/// mass, so the check wants the base tension well above the moving-string term (mass per length
/// × speed²) and passes enough for the friction to converge (see docs/results.md).
pub fn capstan_check(mu: f64, theta: f64, base_tension: f64, cfg: &CableConfig) -> Result<CapstanCheck, TetherError> {
    let scene = Scene::new(Bounds::square(1.0), vec![Obstacle::circle(Vec2::new(0.0, 0.0), POST)]);
    let rho = POST + cfg.radius;
    // The arc runs counter-clockwise from angle a0 to a0 + θ; the legs are tangent to it.
    let a0 = -0.5 * std::f64::consts::PI;
    let on = |a: f64| Vec2::new(rho * a.cos(), rho * a.sin());
    let tangent = |a: f64| Vec2::new(-a.sin(), a.cos());
    let arc_points = ((theta * rho / 0.002).ceil() as usize).max(2);
    let mut pts = vec![on(a0) - tangent(a0) * LEG];
    pts.extend((0..=arc_points).map(|k| on(a0 + theta * k as f64 / arc_points as f64)));
    let a1 = a0 + theta;
    let pull_dir = tangent(a1);
    pts.push(on(a1) + pull_dir * LEG);
    let length = tmpd_geom::polyline_length(&pts);
    let cfg =
        CableConfig { friction: mu, initial_length: length, max_length: length, min_length: length, ..cfg.clone() };
    let mut cable = Cable::laid(&scene, &pts, &cfg)?;
    let to = cable.end() + pull_dir * PULL;
    let measured = cable.pull(base_tension, to, cfg.speed)?.unwrap_or(f64::NAN);
    let predicted = (mu * theta).exp();
    Ok(CapstanCheck {
        mu,
        theta,
        predicted,
        measured,
        error: measured / predicted - 1.0,
        particles: cfg.particles,
        iterations: cfg.iterations,
        speed: cfg.speed,
        base_tension,
        substep: cable.substep_length(),
    })
}
