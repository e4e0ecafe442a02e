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

/// `--veto end|along`: when the tethered planners check the tangle-free constraint (issue 16).
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum VetoArg {
    /// On the taut tether once the step is done (the paper's).
    End,
    /// At every instant: history ∪ every prefix of the step.
    Along,
}

impl From<VetoArg> for tmpd_topo::VetoMode {
    fn from(v: VetoArg) -> Self {
        match v {
            VetoArg::End => tmpd_topo::VetoMode::End,
            VetoArg::Along => tmpd_topo::VetoMode::Along,
        }
    }
}

/// `--scene SCENE --path PATH`: a scene and an executed path in it (anchor first).
#[derive(clap::Args)]
pub struct SceneAndPath {
    /// Scene JSON file.
    #[arg(long)]
    pub scene: std::path::PathBuf,
    /// Path JSON file `{"points": [[x, y], ...]}`, anchor first.
    #[arg(long)]
    pub path: std::path::PathBuf,
}

impl SceneAndPath {
    /// Reads both files and checks the path is collision-free in the scene (to the tether model's
    /// chord tolerance); errors name the file.
    pub fn read(&self) -> anyhow::Result<(tmpd_geom::Scene, Vec<tmpd_geom::Vec2>)> {
        use anyhow::Context;
        let s = tmpd_io::read_scene(&self.scene)?;
        let p = tmpd_io::read_path(&self.path)?;
        s.check_path(&p, 0.0, tmpd_topo::PATH_TOLERANCE)
            .with_context(|| format!("path file {} is not collision-free", self.path.display()))?;
        Ok((s, p))
    }
}
