//! The cable's physical and numerical parameters.

use crate::TetherError;
use serde::{Deserialize, Serialize};

/// Parameters of the simulated cable (SI units: metres, seconds; unit particle mass).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CableConfig {
    /// Number of particles, anchor and robot end included.
    pub particles: usize,
    /// Cable radius: contacts keep every segment this far from every obstacle.
    pub radius: f64,
    /// Compliance of the distance constraints (inverse stiffness; 0 = inextensible).
    pub compliance: f64,
    /// Constraint passes per substep (the chain solved exactly, then contacts, each pass).
    pub iterations: usize,
    /// Compliance of the bending constraints (each particle to its second neighbour, resisting
    /// folding only); `None` = a perfectly flexible cable.
    pub bending_compliance: Option<f64>,
    /// Velocity damping rate (1/s): the water drag of an ROV tether, so a slack cable comes to rest.
    pub damping: f64,
    /// Robot speed along the executed path (m/s).
    pub speed: f64,
    /// Largest distance any particle may move in one substep. Kept below the cable radius, so a
    /// segment that starts a substep outside every obstacle cannot cross one: no tunnelling.
    pub max_move: f64,
    /// Longest substep (s); substeps are shortened so the robot moves at most `max_move` in one.
    pub max_substep: f64,
    /// Length of cable paid out at the start (m).
    pub initial_length: f64,
    /// Shortest and longest length the winch allows (m).
    pub min_length: f64,
    /// Length of cable on the winch (m).
    pub max_length: f64,
    /// Stretch the winch holds (polyline length / rest length − 1): a gently taut cable.
    pub target_stretch: f64,
    /// Top winch speed (m/s; at least `speed` is used, so it keeps up with the robot).
    pub winch_speed: f64,
    /// Fraction of the stretch error the winch corrects per substep: it changes the length by
    /// `relaxation · (stretch − target) · length` (within its top speed), paying out when the
    /// robot pulls and reeling in when the cable is slack. Below 1 for a stable loop.
    pub winch_relaxation: f64,
    /// Measure the smallest segment–obstacle distance after every substep (for reports; costs a
    /// contact pass).
    pub track_clearance: bool,
    /// Longest settle phase after the robot stops (s of simulated time).
    pub settle_time: f64,
    /// The cable has settled when no particle moved faster than this (m/s) on average over the
    /// last `settle_window` and the stretch is within `settle_stretch` of its target.
    pub settle_speed: f64,
    /// See `settle_speed` (s).
    pub settle_window: f64,
    /// See `settle_speed`.
    pub settle_stretch: f64,
    /// Coulomb friction coefficient μ at the cable–obstacle contacts (0: frictionless, as
    /// before; static and kinetic equal). Position-based in each constraint pass, its multiplier
    /// accumulated over the substep and bounded by μ times the normal one; needs `iterations ≥
    /// 4` ([`CableConfig::MIN_FRICTION_PASSES`]; the commands raise it to
    /// [`CableConfig::FRICTION_PASSES`]).
    pub friction: f64,
    /// Hold the anchor end with this constant tension (N, along the cable) instead of pinning
    /// it: the capstan check's base. `None`: pinned (the tether's anchor).
    pub base_tension: Option<f64>,
}

impl Default for CableConfig {
    fn default() -> Self {
        Self {
            particles: 200,
            radius: 0.004,
            compliance: 9e-7,
            iterations: 2,
            bending_compliance: None,
            damping: 5.0,
            speed: 0.5,
            max_move: 0.003,
            max_substep: 1.0 / 160.0,
            initial_length: 0.01,
            min_length: 0.01,
            max_length: 8.0,
            target_stretch: 5e-3,
            winch_speed: 0.5,
            winch_relaxation: 0.3,
            track_clearance: true,
            settle_time: 20.0,
            settle_speed: 2e-3,
            settle_window: 0.5,
            settle_stretch: 1e-3,
            friction: 0.0,
            base_tension: None,
        }
    }
}

impl CableConfig {
    /// The fastest robot speed the simulator supports (m/s); faster speeds only cost more
    /// substeps, but this bound keeps a typo from asking for billions of them.
    pub const MAX_SPEED: f64 = 10.0;
    /// The constraint passes per substep `tmpd tether-sim --mu` and `tmpd bench --mu` raise a
    /// frictional cable to: its multipliers converge over the passes (the capstan check,
    /// docs/results.md: within 1 % of e^{μθ} at 16, 8.5 % at 8 for a ratio of 111).
    pub const FRICTION_PASSES: usize = 8;
    /// The fewest passes friction runs with at all: at 4 the capstan check holds to within 3.3 %
    /// up to ratios of about 23, but not beyond (a ratio of 111 comes out at 28).
    pub const MIN_FRICTION_PASSES: usize = 4;

    /// This cable with Coulomb friction `mu` and at least [`CableConfig::FRICTION_PASSES`]
    /// passes: what `tmpd tether-sim --mu` and `tmpd bench --mu` run.
    pub fn with_friction(self, mu: f64) -> Self {
        Self { friction: mu, iterations: self.iterations.max(Self::FRICTION_PASSES), ..self }
    }

    /// Checks every field (finite, positive where it must be, `max_move < radius`).
    pub fn validate(&self) -> Result<(), TetherError> {
        let bad = |field: &'static str, why: &str| Err(TetherError::Config { field, why: why.to_string() });
        if self.particles < 3 {
            return bad("particles", "must be at least 3");
        }
        if !(1..=100).contains(&self.iterations) {
            return bad("iterations", "must be between 1 and 100");
        }
        let positive = [
            ("radius", self.radius),
            ("speed", self.speed),
            ("max_move", self.max_move),
            ("max_substep", self.max_substep),
            ("initial_length", self.initial_length),
            ("min_length", self.min_length),
            ("max_length", self.max_length),
            ("winch_speed", self.winch_speed),
            ("target_stretch", self.target_stretch),
            ("settle_speed", self.settle_speed),
            ("settle_window", self.settle_window),
            ("settle_stretch", self.settle_stretch),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, "must be a finite number > 0");
            }
        }
        let non_negative = [
            ("compliance", self.compliance),
            ("damping", self.damping),
            ("settle_time", self.settle_time),
            ("bending_compliance", self.bending_compliance.unwrap_or(0.0)),
            ("friction", self.friction),
            ("base_tension", self.base_tension.unwrap_or(0.0)),
        ];
        for (field, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, "must be a finite number ≥ 0");
            }
        }
        if self.friction > 0.0 && self.iterations < Self::MIN_FRICTION_PASSES {
            return bad("iterations", "must be at least 4 with friction (its multipliers converge over the passes)");
        }
        if !(self.winch_relaxation > 0.0 && self.winch_relaxation < 1.0) {
            return bad("winch_relaxation", "must lie in (0, 1)");
        }
        if self.max_move >= self.radius {
            return bad("max_move", "must be smaller than radius (else a segment could cross an obstacle edge)");
        }
        if self.speed > Self::MAX_SPEED {
            return bad("speed", "must be at most 10 m/s");
        }
        if self.min_length > self.max_length || self.initial_length > self.max_length {
            return bad("max_length", "must be at least min_length and initial_length");
        }
        Ok(())
    }
}
