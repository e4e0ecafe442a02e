//! One module per subcommand.

pub mod render;
pub mod scene;
pub mod topo;
