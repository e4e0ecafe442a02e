//! # tmpd-topo — winding numbers, exact homotopy and the taut tether
//!
//! - [`winding_number`] / [`winding_vector`]: the paper's fractional winding number (Eq. 1).
//! - [`Barrier`], [`is_tangled`]: topological energy `J_topo = Σ Φ(|W|)` and the tangle test.
//! - [`FreeSpace`]: a scene's free space triangulated once; [`FreeSpace::homotopy_key`] gives a
//!   path's exact homotopy class ([`HomotopyKey`], a reduced crossing word over triangle edges).
//! - [`TetherState`]: anchor + executed history, updated incrementally; its [`TetherState::taut`]
//!   is the taut tether (shortest homotopic path, bends on obstacles, arcs as polygon vertices).
//! - [`SleeveArena`]: interned sleeves, exact homotopy keys for graph searches (Topo-A*).
//! - [`same_winding_class`]: the paper's approximate class test on winding vectors.

mod energy;
mod error;
mod freespace;
mod funnel;
mod sleeve;
mod tether;
mod winding;

pub use energy::{Barrier, DEFAULT_THRESHOLD, is_tangled};
pub use error::TopoError;
pub use freespace::{FreeSpace, FreeSpaceConfig, HomotopyKey, PATH_TOLERANCE};
pub use sleeve::SleeveArena;
pub use tether::{TetherState, taut_tether};
pub use winding::{
    add_segment_winding, angle_turns, cut_crossing, max_abs, segment_winding, winding_number, winding_number_atan2,
    winding_vector,
};

/// The paper's class signature test: two winding vectors are one class when they differ by less
/// than `tolerance` in every component (the reference code uses 0.3). Approximate: the winding
/// vector is abelian and cannot separate every class; use [`HomotopyKey`] for an exact test.
pub fn same_winding_class(a: &[f64], b: &[f64], tolerance: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < tolerance)
}
