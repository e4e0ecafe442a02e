//! # tmpd-tether — a physical tether
//!
//! The paper checks its tether model in Unity with AGX Dynamics' cable; this crate is the open
//! stand-in: a 2D cable as an XPBD particle chain ([`Cable`]) pinned at the anchor, its end dragged
//! along the executed path at a set speed, kept gently taut by a winch that pays out and reels in,
//! in contact with circles and boxes, frictionless or with Coulomb friction ([`capstan_check`]: the
//! capstan equation from the simulation) (no tunnelling: every particle moves less than
//! the cable radius per substep). [`simulate`] runs a path, lets the cable settle after each stop
//! and checks it against the planner's [`tmpd_topo::TetherState`]: same exact homotopy class
//! ([`Agreement::agrees`]) and the Hausdorff distance to the taut tether.

mod cable;
mod capstan;
mod compare;
mod config;
mod contact;
mod error;
mod simulate;

pub use cable::{Cable, Settle};
pub use capstan::{CapstanCheck, capstan_check};
pub use compare::{Agreement, agreement, hausdorff};
pub use config::CableConfig;
pub use error::TetherError;
pub use simulate::{SimReport, simulate};
