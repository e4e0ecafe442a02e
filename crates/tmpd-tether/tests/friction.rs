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

#[test]
fn a_cable_friction_holds_hard_is_never_pulled_into_an_obstacle() {
    // Topo-A*'s trial 11 of Table II (tests/data/friction_runaway.json): at μ = 0.3 friction holds
    // the cable round several obstacles (e^{μθ} up to 42) while the robot drags it on. Holding the
    // particles next to the robot on stretched their segments to ten times their rest length and
    // flung one 9.8 cm into an obstacle in the last step; every stop must keep the cable out of the
    // obstacles and in the tether model's class.
    let data: serde_json::Value = serde_json::from_str(include_str!("data/friction_runaway.json")).unwrap();
    let scene = tmpd_geom::Scene::from_json_value(&data["scene"]).unwrap();
    let path: Vec<tmpd_geom::Vec2> = serde_json::from_value::<Vec<[f64; 2]>>(data["path"].clone())
        .unwrap()
        .into_iter()
        .map(|[x, y]| tmpd_geom::Vec2::new(x, y))
        .collect();
    let breaks: Vec<usize> = serde_json::from_value(data["breaks"].clone()).unwrap();
    let cfg = CableConfig { friction: 0.3, iterations: CableConfig::FRICTION_PASSES, ..CableConfig::default() };
    let reports = tmpd_tether::simulate(&scene, &path, &breaks, &cfg, &mut |_| {}).unwrap();
    assert_eq!(reports.len(), 5);
    for (i, r) in reports.iter().enumerate() {
        let (t, c) = (r.tension_ratio.unwrap(), r.capstan_ratio.unwrap());
        eprintln!(
            "stop {i}: clearance {:.4}, agrees {}, T_robot / T_base {t:.2}, e^μθ {c:.2}",
            r.min_clearance, r.agrees
        );
        assert!(r.min_clearance > 0.0 && r.agrees, "stop {i}: clearance {}, agrees {}", r.min_clearance, r.agrees);
        // No runaway tension either (it reached 24 000 where the capstan law says 42).
        assert!(t < 3.0 * c, "stop {i}: {t} against {c}");
    }
}
