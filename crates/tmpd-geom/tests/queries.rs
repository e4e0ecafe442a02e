//! Properties of the exact queries: gradients match finite differences, segment minima match
//! dense sampling from above and never exceed it.
#![allow(clippy::unwrap_used)]

use proptest::prelude::*;
use tmpd_geom::{Shape, Vec2};

fn shape() -> impl Strategy<Value = Shape> {
    prop_oneof![
        ((-1.0f64..1.0, -1.0f64..1.0), 0.05f64..0.5)
            .prop_map(|(c, r)| Shape::Circle { center: Vec2::new(c.0, c.1), radius: r }),
        ((-1.0f64..1.0, -1.0f64..1.0), (0.05f64..0.5, 0.05f64..0.5))
            .prop_map(|(c, h)| Shape::Box { center: Vec2::new(c.0, c.1), half_extents: Vec2::new(h.0, h.1) }),
    ]
}

fn pt() -> impl Strategy<Value = Vec2> {
    (-1.5f64..1.5, -1.5f64..1.5).prop_map(|(x, y)| Vec2::new(x, y))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(0), ..ProptestConfig::default() })]

    #[test]
    fn gradient_matches_finite_differences(s in shape(), p in pt(), inflate in 0.0f64..0.1) {
        let h = 1e-6;
        let (d, g) = s.sdf_grad(p, inflate);
        let fx = (s.sdf(p + Vec2::new(h, 0.0), inflate) - s.sdf(p - Vec2::new(h, 0.0), inflate)) / (2.0 * h);
        let fy = (s.sdf(p + Vec2::new(0.0, h), inflate) - s.sdf(p - Vec2::new(0.0, h), inflate)) / (2.0 * h);
        // Skip points on the non-differentiable medial axis / centre.
        let smooth = (s.sdf(p + Vec2::new(h, h), inflate) + s.sdf(p - Vec2::new(h, h), inflate) - 2.0 * d).abs() < 1e-9;
        prop_assume!(smooth);
        prop_assert!((g.x - fx).abs() < 1e-5 && (g.y - fy).abs() < 1e-5, "{:?} at {:?}: {:?} vs ({}, {})", s, p, g, fx, fy);
        prop_assert!((g.norm() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn segment_minimum_is_exact(s in shape(), a in pt(), b in pt()) {
        let sampled = (0..=2000).map(|i| s.sdf(a.lerp(b, i as f64 / 2000.0), 0.0)).fold(f64::INFINITY, f64::min);
        let exact = s.segment_sdf(a, b, 0.0);
        prop_assert!(exact <= sampled + 1e-12);
        prop_assert!(sampled - exact < 2.0 * a.dist(b) / 2000.0 + 1e-12);
    }
}
