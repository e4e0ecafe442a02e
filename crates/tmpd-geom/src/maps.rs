//! The base maps of the paper, embedded at compile time from `maps/*.json`: the `EnvDense2D`,
//! `EnvSimple2D` and `EnvNarrowPassageDense2D` environments of `torch_robotics` (the library MPD
//! and TMPD train in), written out as circles and boxes; each file's `source` field says how.

use crate::{GeomError, Scene};

/// Names of the embedded base maps.
pub const BASE_MAPS: [&str; 3] = ["dense2d", "simple2d", "narrow_passage_dense2d"];

/// Loads an embedded base map by name.
pub fn base_map(name: &str) -> Result<Scene, GeomError> {
    let text = match name {
        "dense2d" => include_str!("../maps/dense2d.json"),
        "simple2d" => include_str!("../maps/simple2d.json"),
        "narrow_passage_dense2d" => include_str!("../maps/narrow_passage_dense2d.json"),
        _ => return Err(GeomError::UnknownMap { name: name.to_string() }),
    };
    Scene::from_json_str(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_base_maps_load() {
        let counts: Vec<usize> =
            BASE_MAPS.iter().map(|m| base_map(m).map(|s| s.obstacles.len()).unwrap_or(0)).collect();
        assert_eq!(counts, vec![30, 15, 19]);
        assert!(base_map("nope").is_err());
    }
}
