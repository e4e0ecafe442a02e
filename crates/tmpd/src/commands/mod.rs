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

/// `--veto`: when the tethered planners check the tangle-free constraint (issue 16: `end`,
/// `along`) and which vetoes they apply (issue 20: `winding`, `capstan`, `both`); one of each
/// kind, comma-separated or repeated, e.g. `--veto along,capstan`.
#[derive(Clone, Copy, Debug, PartialEq, clap::ValueEnum)]
pub enum VetoArg {
    /// On the taut tether once the step is done (the paper's).
    End,
    /// At every instant: history ∪ every prefix of the step.
    Along,
    /// The paper's winding veto `max |W| < W_th` alone (default).
    Winding,
    /// The capstan (snag) veto `e^{μθ} < K` alone (`--mu`, `--max-tension-ratio`).
    Capstan,
    /// Both vetoes.
    Both,
}

/// `--veto`, `--mu`, `--max-tension-ratio`: the vetoes of the tethered planners (`tmpd plan`,
/// `tmpd bench`).
#[derive(clap::Args, Clone)]
pub struct VetoArgs {
    /// When a tethered planner checks the veto: `end` (the paper's: the taut tether after the
    /// path) or `along` (every prefix of the path); and which: `winding` (the paper's |W| < W_th),
    /// `capstan` (the snag veto e^{μθ} < K alone: --mu, --max-tension-ratio) or `both`. One of
    /// each, e.g. `--veto along,capstan`; default `end,winding`. MPD and RRTConnect have no veto:
    /// they ignore it (`tmpd plan` refuses `capstan`/`both` for them).
    #[arg(long, value_enum, value_delimiter = ',')]
    pub veto: Vec<VetoArg>,
    /// Friction coefficient μ of the capstan veto (default 0.3); `tmpd plan` also reports the
    /// path's `capstan_ratio` at it with any planner, `tmpd bench` its capstan summary, and with
    /// `--simulate-tether` the simulated cable gets this friction (`tether.jsonl`: each step's
    /// `tension_ratio` and `capstan_ratio`; `results.json` → `tether_sim`: `tension_spearman`).
    #[arg(long)]
    pub mu: Option<f64>,
    /// The capstan veto's largest tension ratio K (default 5): the taut tether holds
    /// e^{μθ} < K at every vertex of the path; `tmpd bench` reports the share of trials under it.
    #[arg(long)]
    pub max_tension_ratio: Option<f64>,
}

impl VetoArgs {
    /// The mode and kind named (each `None` where none is) and the capstan setting.
    pub fn parse(
        &self,
    ) -> anyhow::Result<(Option<tmpd_topo::VetoMode>, Option<tmpd_diffusion::VetoKind>, tmpd_topo::CapstanVeto)> {
        let (mode, kind) = parse_vetoes(&self.veto)?;
        Ok((mode, kind, capstan_arg(self.mu, self.max_tension_ratio)?))
    }
}

/// What a `--veto` list says: the mode and the kind, each `None` where it names none.
fn parse_vetoes(list: &[VetoArg]) -> anyhow::Result<(Option<tmpd_topo::VetoMode>, Option<tmpd_diffusion::VetoKind>)> {
    use tmpd_diffusion::VetoKind;
    use tmpd_topo::VetoMode;
    let (mut mode, mut kind) = (None, None);
    for &v in list {
        let (m, k) = match v {
            VetoArg::End => (Some(VetoMode::End), None),
            VetoArg::Along => (Some(VetoMode::Along), None),
            VetoArg::Winding => (None, Some(VetoKind::Winding)),
            VetoArg::Capstan => (None, Some(VetoKind::Capstan)),
            VetoArg::Both => (None, Some(VetoKind::Both)),
        };
        if m.is_some() && mode.is_some_and(|x| Some(x) != m) {
            anyhow::bail!("--veto names both end and along: give one");
        }
        if k.is_some() && kind.is_some_and(|x| Some(x) != k) {
            anyhow::bail!("--veto names more than one of winding, capstan, both: give one");
        }
        mode = mode.or(m);
        kind = kind.or(k);
    }
    Ok((mode, kind))
}

/// The capstan veto's `--mu` and `--max-tension-ratio` (defaults μ = 0.3, K = 5), checked.
fn capstan_arg(mu: Option<f64>, max_ratio: Option<f64>) -> anyhow::Result<tmpd_topo::CapstanVeto> {
    let d = tmpd_topo::CapstanVeto::default();
    let c = tmpd_topo::CapstanVeto { mu: mu.unwrap_or(d.mu), max_ratio: max_ratio.unwrap_or(d.max_ratio) };
    match c.invalid() {
        Some(("mu", v, expected)) => anyhow::bail!("--mu must be {expected}, got {v}"),
        Some((_, v, expected)) => anyhow::bail!("--max-tension-ratio must be {expected}, got {v}"),
        None => Ok(c),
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
