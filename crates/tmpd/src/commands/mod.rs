//! One module per subcommand.

pub mod demo;
pub mod render;
pub mod scene;
pub mod topo;
