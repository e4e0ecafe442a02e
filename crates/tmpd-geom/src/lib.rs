//! # tmpd-geom — scenes and exact geometry
//!
//! - [`Scene`]: rectangular [`Bounds`] and [`Obstacle`]s ([`Shape::Circle`], [`Shape::Box`]),
//!   loaded from and saved to the design's JSON format with strict validation ([`GeomError`] names
//!   the field, e.g. `obstacles[3].radius`).
//! - Signed distances with analytic gradients ([`Shape::sdf_grad`], [`Scene::sdf_grad`]) and exact
//!   segment queries ([`Shape::segment_sdf`], [`Scene::segment_is_free`]): no point sampling.
//! - The paper's base maps ([`base_map`]), its random benchmark scenes ([`random_scene`]) and
//!   lifelong trials ([`sample_trial`]) and collision-free random walks ([`random_walk`]), all
//!   deterministic for a seed.
//! - [`ObstacleGrid`]: the obstacles within a reach of a point, by uniform grid cell (the
//!   guidance's collision hinge and the cable's contacts).

mod components;
mod error;
mod generate;
mod grid;
mod json;
mod maps;
pub mod query;
mod scene;
mod trial;
mod vec2;
mod walk;

pub use components::{ComponentId, Components, Lattice};
pub use error::GeomError;
pub use generate::{SceneGenConfig, random_scene};
pub use grid::ObstacleGrid;
pub use maps::{BASE_MAPS, base_map};
pub use scene::{Bounds, Obstacle, Scene, Shape, path_from_json_str, path_to_json_string};
pub use trial::{Trial, TrialConfig, sample_trial};
pub use vec2::{Vec2, atan2_approx, polyline_length, resample_polyline, smoothness};
pub use walk::random_walk;

/// A seed for stream `stream` of a run seeded with `seed` (SplitMix64 of both), so parallel work
/// items draw independent, reproducible randomness whatever the thread count.
pub fn derive_seed(seed: u64, stream: u64) -> u64 {
    let mut z = seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(0x6A09_E667_F3BC_C909);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
