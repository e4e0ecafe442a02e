//! # tmpd-topo — winding numbers, exact homotopy and the taut tether
//!
//! - [`winding_number`] / [`winding_vector`]: the paper's fractional winding number (Eq. 1).
//! - [`Barrier`], [`Veto`]: topological energy `J_topo = Σ Φ(|W|)` and the tangle-free constraint,
//!   checked at the end of a path or, [`VetoMode::Along`], at every instant ([`max_abs_winding_along`]).
//! - [`FreeSpace`]: a scene's free space triangulated once; [`FreeSpace::homotopy_key`] gives a
//!   path's exact homotopy class ([`HomotopyKey`], a reduced crossing word over triangle edges).
//! - [`TetherState`]: anchor + executed history, updated incrementally; its [`TetherState::taut`]
//!   is the taut tether (shortest homotopic path, bends on obstacles, arcs as polygon vertices);
//!   [`TetherState::max_taut_length_along`] and [`within_tether_length`]: a tether length budget.
//! - [`SleeveArena`]: interned sleeves, exact homotopy keys for graph searches (Topo-A*).
//! - [`ClassKey`]: how classes are told apart (exact, or the paper's [`same_winding_class`]).

mod class;
mod contacts;
mod energy;
mod error;
mod freespace;
mod funnel;
mod report;
mod sleeve;
mod tether;
mod winding;

pub use class::{ClassKey, same_winding_class, winding_cell};
pub use contacts::{Contact, ContactStacks, Followed};
pub use energy::{Barrier, DEFAULT_THRESHOLD, Veto, VetoMode, is_tangled, max_abs_winding_along};
pub use error::TopoError;
pub use freespace::{FreeSpace, FreeSpaceConfig, HomotopyKey, PATH_TOLERANCE};
pub use report::{PathReport, path_report};
pub use sleeve::SleeveArena;
pub use tether::{
    CapstanVeto, SearchTether, TautReading, TetherState, slides, taut_tether, within_limits, within_tether_length,
};
pub use winding::{
    add_segment_winding, angle_turns, cut_crossing, max_abs, segment_winding, winding_number, winding_number_atan2,
    winding_vector,
};
