//! Scene and path JSON: round trips and field-naming errors.
#![allow(clippy::unwrap_used)]

use tmpd_geom::{GeomError, Obstacle, Scene, Vec2, base_map, path_from_json_str};

fn err(text: &str) -> String {
    Scene::from_json_str(text).expect_err("must be rejected").to_string()
}

const OK: &str = r#"{"bounds": {"min": [-1, -1], "max": [1, 1]}, "obstacles": [
  {"type": "circle", "center": [0.1, 0.2], "radius": 0.1},
  {"type": "box", "center": [-0.5, 0.5], "half_extents": [0.1, 0.05], "fixed": false}]}"#;

#[test]
fn round_trip() {
    let s = Scene::from_json_str(OK).unwrap();
    assert_eq!(s.obstacles[0], Obstacle::circle(Vec2::new(0.1, 0.2), 0.1));
    assert_eq!(s.obstacles[1], Obstacle::rect(Vec2::new(-0.5, 0.5), Vec2::new(0.1, 0.05)).with_fixed(false));
    assert_eq!(Scene::from_json_str(&s.to_json_string()).unwrap(), s);
    let d = base_map("dense2d").unwrap();
    assert_eq!(Scene::from_json_str(&d.to_json_string()).unwrap(), d);
}

#[test]
fn errors_name_the_field() {
    assert!(err(r#"{"bounds": {"min": [-1, -1], "max": [1, 1]}, "obstacles": [{"type": "circle", "center": [0, 0], "radius": -0.1}]}"#)
        .contains("obstacles[0].radius: must be positive"));
    assert!(err(r#"{"bounds": {"min": [-1, -1], "max": [1, 1]}, "obstacles": [{"type": "circle", "center": [0, 0], "radius": 0.1, "colour": 1}]}"#)
        .contains("obstacles[0].colour: unknown field"));
    assert!(
        err(r#"{"bounds": {"min": [-1, -1], "max": [1, 1]}, "obstacles": [], "extra": 1}"#)
            .contains("extra: unknown field")
    );
    assert!(err(r#"{"bounds": {"min": [-1, -1], "max": [1, 1]}, "obstacles": [{"type": "box", "center": [3, 0], "half_extents": [0.1, 0.1]}]}"#)
        .contains("obstacles[0].center: (3, 0) lies outside the scene bounds"));
    assert!(err(r#"{"bounds": {"min": [-1, -1], "max": [1, 1]}, "obstacles": [{"type": "box", "center": [0, 0], "half_extents": [0.1, 0]}]}"#)
        .contains("obstacles[0].half_extents"));
    assert!(
        err(r#"{"bounds": {"min": [-1, -1], "max": [1, 1]}, "obstacles": [{"type": "star", "center": [0, 0]}]}"#)
            .contains("obstacles[0].type: unknown obstacle type 'star'")
    );
    assert!(err(r#"{"bounds": {"min": [1, -1], "max": [-1, 1]}, "obstacles": []}"#).contains("bounds"));
    assert!(err(r#"{"bounds": {"min": [-1, -1], "max": [1, 1]}, "obstacles": [{"type": "circle", "center": [0, "x"], "radius": 0.1}]}"#)
        .contains("obstacles[0].center[1]: expected a number"));
    assert!(err(r#"{"bounds": {"min": [-1, -1]}, "obstacles": []}"#).contains("bounds.max: missing field"));
    assert!(matches!(Scene::from_json_str("{\"bounds\": "), Err(GeomError::Json { line: 1, .. })));
    assert!(matches!(
        Scene::from_json_str(r#"{"bounds": {"min": [-1, -1], "max": [1e999, 1]}, "obstacles": []}"#),
        Err(GeomError::Json { .. })
    ));
}

#[test]
fn paths() {
    assert_eq!(
        path_from_json_str(r#"{"points": [[0, 1], [2.5, 3]]}"#).unwrap(),
        vec![Vec2::new(0.0, 1.0), Vec2::new(2.5, 3.0)]
    );
    assert!(matches!(path_from_json_str(r#"{"points": []}"#), Err(GeomError::EmptyPath)));
    assert!(path_from_json_str(r#"{"points": [[0, 1, 2]]}"#).unwrap_err().to_string().contains("points[0]"));
    assert!(
        path_from_json_str(r#"{"points": [[0, 1]], "speed": 2}"#)
            .unwrap_err()
            .to_string()
            .contains("speed: unknown field")
    );
}

#[test]
fn path_checks_name_segment_and_obstacle() {
    let s = Scene::from_json_str(OK).unwrap();
    let e = s.check_path(&[Vec2::new(-0.9, 0.2), Vec2::new(-0.8, 0.2), Vec2::new(0.9, 0.2)], 0.0, 0.0).unwrap_err();
    assert!(matches!(e, GeomError::Collision { segment: 1, obstacle: 0, .. }), "{e}");
    assert!(matches!(
        s.check_path(&[Vec2::new(0.0, -0.5), Vec2::new(0.0, -1.5)], 0.0, 0.0),
        Err(GeomError::OutOfBounds { index: 1, .. })
    ));
    assert!(s.check_path(&[Vec2::new(-0.9, -0.5), Vec2::new(0.9, -0.5)], 0.05, 0.0).is_ok());
    assert!(matches!(s.check_path(&[], 0.0, 0.0), Err(GeomError::EmptyPath)));
}
