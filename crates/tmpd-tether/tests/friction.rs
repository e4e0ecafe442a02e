//! Coulomb friction in the cable (issue 20): the capstan equation from the simulation.
#![allow(clippy::unwrap_used, missing_docs)]

use std::f64::consts::PI;
use tmpd_tether::{CableConfig, capstan_check};

fn cfg(iterations: usize) -> CableConfig {
    CableConfig { speed: 0.05, iterations, ..CableConfig::default() }
}

#[test]
fn a_cable_sliding_half_round_a_post_holds_e_to_the_mu_theta() {
    let c = capstan_check(0.3, PI, 10.0, &cfg(8)).unwrap();
    assert!((c.predicted - (0.3 * PI).exp()).abs() < 1e-12);
    assert!(c.error.abs() < 0.1, "T_robot / T_base {} vs e^(μθ) {}", c.measured, c.predicted);
    // Friction needs the passes to converge: fewer are refused.
    assert!(matches!(
        capstan_check(0.3, PI, 10.0, &cfg(2)),
        Err(tmpd_tether::TetherError::Config { field: "iterations", .. })
    ));
}

#[test]
fn without_friction_the_tension_is_the_same_at_both_ends() {
    // μ = 0: the frictionless cable of before (the friction pass does not run), however far it wraps.
    let c = capstan_check(0.0, 2.0 * PI, 10.0, &cfg(8)).unwrap();
    assert!(c.measured > 0.0 && c.error.abs() < 0.05, "{c:?}");
}

#[test]
fn bad_friction_settings_are_errors_naming_the_field() {
    for (bad, field) in [
        (CableConfig { friction: -0.1, ..CableConfig::default() }, "friction"),
        (CableConfig { base_tension: Some(f64::NAN), ..CableConfig::default() }, "base_tension"),
    ] {
        match bad.validate() {
            Err(tmpd_tether::TetherError::Config { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{other:?}"),
        }
    }
}
