//! The error type of `tmpd-bench`.

use std::path::PathBuf;
use tmpd_diffusion::PlannerKind;

/// Everything that can go wrong in a benchmark run, a figure or a cable replay.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// A file could not be read or written (the source names it).
    #[error(transparent)]
    File(#[from] tmpd_io::IoError),
    /// The output folder could not be created.
    #[error("cannot create {}", path.display())]
    CreateDir {
        /// The folder.
        path: PathBuf,
        /// The operating system's account.
        source: std::io::Error,
    },
    /// A JSON file of the run is not valid.
    #[error("invalid {}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// serde's account.
        source: serde_json::Error,
    },
    /// The output folder holds a run with another configuration.
    #[error("{} holds a run with another configuration; use another --out or delete it", dir.display())]
    OtherRun {
        /// The folder.
        dir: PathBuf,
    },
    /// One trial of one planner failed to run (not to plan: a failed plan is a result).
    #[error("trial {trial} with {planner}")]
    Trial {
        /// The trial.
        trial: usize,
        /// The planner.
        planner: PlannerKind,
        /// What failed.
        source: Box<BenchError>,
    },
    /// A record's scene or a trial's sampling failed.
    #[error(transparent)]
    Geom(#[from] tmpd_geom::GeomError),
    /// The topology of a scene or a path failed.
    #[error(transparent)]
    Topo(#[from] tmpd_topo::TopoError),
    /// A planner could not be built (the registry's error).
    #[error(transparent)]
    Diffusion(#[from] tmpd_diffusion::DiffusionError),
    /// The simulated cable failed.
    #[error(transparent)]
    Cable(#[from] tmpd_tether::TetherError),
    /// A figure asked for a trial that has no records.
    #[error("no records of trial {trial}")]
    NoRecords {
        /// The trial.
        trial: usize,
    },
    /// TMPD planned no step of the trial a figure shows.
    #[error("TMPD planned no step of trial {trial}")]
    NoPlannedStep {
        /// The trial.
        trial: usize,
    },
    /// A picture's file name has no supported extension.
    #[error("unsupported picture format for {} (use {supported})", path.display())]
    PictureFormat {
        /// The file.
        path: PathBuf,
        /// The extensions that work.
        supported: &'static str,
    },
    /// An animation got no frames.
    #[error("no frames to draw into {}", path.display())]
    NoFrames {
        /// The file.
        path: PathBuf,
    },
    /// The plotting library failed (its errors carry no type to keep, only a description).
    #[error("drawing failed: {reason}")]
    Drawing {
        /// plotters' description.
        reason: String,
    },
    /// `tmpd bench merge`: the shards cannot be merged into one run (what is wrong says why).
    #[error("cannot merge the shards: {what}")]
    Merge {
        /// What is wrong (naming the folder, the trial or the shard).
        what: String,
    },
    /// A worker thread panicked.
    #[error("a trial thread panicked")]
    ThreadPanicked,
    /// The worker pool could not be started.
    #[error(transparent)]
    Pool(#[from] rayon::ThreadPoolBuildError),
}

/// `Result` with a [`BenchError`].
pub type Result<T, E = BenchError> = std::result::Result<T, E>;
