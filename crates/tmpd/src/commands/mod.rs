//! One module per subcommand.

pub mod bench;
pub mod data;
pub mod demo;
pub mod plan;
pub mod render;
pub mod scene;
pub mod tether_sim;
pub mod topo;
pub mod train;
