//! The expert dataset (MPD): contexts of start/goal pairs, each with expert trajectories, stored as
//! safetensors (`trajectories` [N, H, 2] f32, `start` [N, 2] f32, `goal` [N, 2] f32, `context` [N]
//! i64), so that `safetensors.numpy.load_file` opens it in one line.

use crate::{ExpertConfig, ExpertReject, expert_trajectory};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safetensors::tensor::{Dtype, TensorView};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use tmpd_geom::{Components, Lattice, Scene, Vec2, derive_seed};

/// Parameters of dataset generation; the defaults are MPD's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DataConfig {
    /// Number of start/goal contexts.
    pub contexts: usize,
    /// Trajectories per context.
    pub per_context: usize,
    /// Start and goal are farther apart than this.
    pub min_start_goal_distance: f64,
    /// Expert attempts per start/goal pair before the pair is replaced by a new one.
    pub attempts_per_pair: usize,
    /// The expert pipeline.
    pub expert: ExpertConfig,
}

impl Default for DataConfig {
    fn default() -> Self {
        Self {
            contexts: 500,
            per_context: 20,
            min_start_goal_distance: 1.0,
            attempts_per_pair: 60,
            expert: ExpertConfig::default(),
        }
    }
}

/// Counts of discarded work.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Rejections {
    /// RRTConnect found no path.
    pub no_rrt_path: usize,
    /// The optimised trajectory collided.
    pub collision: usize,
    /// Start/goal pairs given up after `attempts_per_pair` attempts.
    pub replaced_pairs: usize,
}

impl std::ops::AddAssign for Rejections {
    fn add_assign(&mut self, o: Self) {
        self.no_rrt_path += o.no_rrt_path;
        self.collision += o.collision;
        self.replaced_pairs += o.replaced_pairs;
    }
}

/// One finished context.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContextData {
    /// Context index.
    pub index: usize,
    /// Start of every trajectory.
    pub start: Vec2,
    /// Goal of every trajectory.
    pub goal: Vec2,
    /// `per_context` trajectories of `horizon` waypoints.
    pub trajectories: Vec<Vec<Vec2>>,
    /// What was discarded on the way.
    pub rejections: Rejections,
}

/// The contexts of one dataset run: start/goal pairs are drawn within one connected component of
/// the robot's free space (at a 0.05 clearance dense2d splits into several pockets, and a pair in
/// two of them would cost `attempts_per_pair` failed RRT runs), on a grid built once per run.
pub struct ContextGenerator<'a> {
    scene: &'a Scene,
    cfg: &'a DataConfig,
    components: Components,
}

impl<'a> ContextGenerator<'a> {
    /// Cells per side of the free-space grid (a filter only: the expert checks every trajectory
    /// exactly).
    const CELLS: usize = 200;
    /// Draws of a point before the search for one start/goal pair gives up.
    pub const MAX_DRAWS: usize = 1_000_000;
    /// Start/goal pairs given up on (see [`DataConfig::attempts_per_pair`]) before a context fails.
    pub const MAX_REPLACED_PAIRS: usize = 20;

    /// The generator of `cfg`'s contexts on `scene`; [`DatasetError::NoFreeSpace`] when the robot
    /// radius leaves no room on the scene.
    pub fn new(scene: &'a Scene, cfg: &'a DataConfig) -> Result<Self, DatasetError> {
        let no_room = || DatasetError::NoFreeSpace { robot_radius: cfg.expert.robot_radius };
        let lattice = Lattice::cell_centres(&scene.bounds, Self::CELLS).ok_or_else(no_room)?;
        let components = Components::new(scene, cfg.expert.robot_radius, lattice);
        if components.is_empty() {
            return Err(no_room());
        }
        Ok(Self { scene, cfg, components })
    }

    /// Generates context `index` of a run seeded with `seed`; it depends on nothing else, so
    /// contexts can run in any order, on any number of threads, and be resumed.
    pub fn generate(&self, seed: u64, index: usize) -> Result<ContextData, DatasetError> {
        let (scene, cfg) = (self.scene, self.cfg);
        let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, index as u64));
        let mut rejections = Rejections::default();
        loop {
            let (start, goal) = self.pair(&mut rng).ok_or(DatasetError::NoStartGoalPair {
                context: index,
                min_distance: cfg.min_start_goal_distance,
                draws: Self::MAX_DRAWS,
            })?;
            let mut trajectories = Vec::with_capacity(cfg.per_context);
            for _ in 0..cfg.attempts_per_pair {
                match expert_trajectory(scene, start, goal, &cfg.expert, &mut rng) {
                    Ok(t) => trajectories.push(t),
                    Err(ExpertReject::NoRrtPath) => rejections.no_rrt_path += 1,
                    Err(ExpertReject::Collision) => rejections.collision += 1,
                }
                if trajectories.len() == cfg.per_context {
                    return Ok(ContextData { index, start, goal, trajectories, rejections });
                }
            }
            rejections.replaced_pairs += 1;
            if rejections.replaced_pairs >= Self::MAX_REPLACED_PAIRS {
                return Err(DatasetError::NoExpertTrajectories {
                    context: index,
                    pairs: rejections.replaced_pairs,
                    per_context: cfg.per_context,
                    attempts_per_pair: cfg.attempts_per_pair,
                });
            }
        }
    }

    /// A start/goal pair, both free, farther apart than `min_start_goal_distance`, in one
    /// component; `None` after [`Self::MAX_DRAWS`] point draws.
    fn pair(&self, rng: &mut ChaCha8Rng) -> Option<(Vec2, Vec2)> {
        let (scene, r) = (self.scene, self.cfg.expert.robot_radius);
        let (lo, hi) = (scene.bounds.min, scene.bounds.max);
        let mut draws = 0;
        let mut sample = |rng: &mut ChaCha8Rng| {
            while draws < Self::MAX_DRAWS {
                draws += 1;
                let p = Vec2::new(rng.random_range(lo.x..=hi.x), rng.random_range(lo.y..=hi.y));
                if scene.point_is_free(p, r) {
                    return Some(p);
                }
            }
            None
        };
        loop {
            let start = sample(rng)?;
            let goal = sample(rng)?;
            // The nearest cell's component, not the exact `Components::component`: the datasets
            // made so far were drawn with this filter, and the exact one would draw other pairs.
            let component = self.components.nearest(start);
            if start.dist(goal) > self.cfg.min_start_goal_distance
                && component.is_some()
                && component == self.components.nearest(goal)
            {
                return Some((start, goal));
            }
        }
    }
}

/// Generates context `index` of a run seeded with `seed` (see [`ContextGenerator::generate`];
/// a run of many contexts builds the generator once instead).
pub fn generate_context(scene: &Scene, cfg: &DataConfig, seed: u64, index: usize) -> Result<ContextData, DatasetError> {
    ContextGenerator::new(scene, cfg)?.generate(seed, index)
}

/// Errors generating a dataset or reading a dataset file.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// No point of the scene keeps the robot radius clear of the obstacles and bounds.
    #[error("a robot of radius {robot_radius} has no free space on this map")]
    NoFreeSpace {
        /// The robot radius.
        robot_radius: f64,
    },
    /// No start/goal pair farther apart than `min_distance` in one free region was drawn.
    #[error(
        "context {context}: no start/goal pair more than {min_distance} apart in one free region after {draws} point draws"
    )]
    NoStartGoalPair {
        /// The context.
        context: usize,
        /// The required distance between start and goal.
        min_distance: f64,
        /// Points drawn.
        draws: usize,
    },
    /// Every start/goal pair tried gave fewer than `per_context` expert trajectories.
    #[error(
        "context {context}: {pairs} start/goal pairs each gave fewer than {per_context} expert trajectories in {attempts_per_pair} attempts"
    )]
    NoExpertTrajectories {
        /// The context.
        context: usize,
        /// Pairs given up on.
        pairs: usize,
        /// Trajectories a context needs.
        per_context: usize,
        /// Expert attempts per pair.
        attempts_per_pair: usize,
    },
    /// Not a safetensors file.
    #[error("not a valid safetensors file")]
    Format(#[source] safetensors::SafeTensorError),
    /// A tensor the dataset needs is missing.
    #[error("tensor '{name}' is missing")]
    MissingTensor {
        /// Tensor name.
        name: &'static str,
    },
    /// A tensor has another dtype or shape than the dataset's.
    #[error("tensor '{name}' is {found_dtype} of shape {found:?}, expected {expected_dtype} of shape {expected}")]
    TensorShape {
        /// Tensor name.
        name: &'static str,
        /// The dtype it must have.
        expected_dtype: &'static str,
        /// The shape it must have (`?` for any size).
        expected: &'static str,
        /// Its dtype.
        found_dtype: String,
        /// Its shape.
        found: Vec<usize>,
    },
    /// A trajectory holds a NaN or infinite coordinate.
    #[error("trajectory {trajectory} holds a non-finite coordinate")]
    NonFinite {
        /// Its index.
        trajectory: usize,
    },
}

/// An expert dataset in memory.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Dataset {
    /// Waypoints per trajectory.
    pub horizon: usize,
    /// All trajectories, flattened: trajectory `i` is `points[i·H .. (i+1)·H]`.
    pub points: Vec<[f32; 2]>,
    /// Start of each trajectory.
    pub start: Vec<[f32; 2]>,
    /// Goal of each trajectory.
    pub goal: Vec<[f32; 2]>,
    /// Context index of each trajectory.
    pub context: Vec<i64>,
}

fn f32_bytes(v: &[[f32; 2]]) -> Vec<u8> {
    v.iter().flat_map(|p| p.iter().flat_map(|x| x.to_le_bytes())).collect()
}

fn to_f32(p: Vec2) -> [f32; 2] {
    [p.x as f32, p.y as f32]
}

impl Dataset {
    /// Collects contexts (in the given order) into a dataset.
    pub fn from_contexts(horizon: usize, contexts: &[ContextData]) -> Self {
        let mut d = Dataset { horizon, ..Default::default() };
        for c in contexts {
            for t in &c.trajectories {
                d.points.extend(t.iter().map(|&p| to_f32(p)));
                d.start.push(to_f32(c.start));
                d.goal.push(to_f32(c.goal));
                d.context.push(c.index as i64);
            }
        }
        d
    }

    /// Number of trajectories.
    pub fn len(&self) -> usize {
        self.context.len()
    }

    /// Whether there are no trajectories.
    pub fn is_empty(&self) -> bool {
        self.context.is_empty()
    }

    /// Trajectory `i` as points.
    pub fn trajectory(&self, i: usize) -> &[[f32; 2]] {
        &self.points[i * self.horizon..(i + 1) * self.horizon]
    }

    /// The safetensors bytes, with `metadata` in the header.
    pub fn to_safetensors(&self, metadata: HashMap<String, String>) -> Result<Vec<u8>, DatasetError> {
        let n = self.len();
        let traj = f32_bytes(&self.points);
        let (start, goal) = (f32_bytes(&self.start), f32_bytes(&self.goal));
        let ctx: Vec<u8> = self.context.iter().flat_map(|c| c.to_le_bytes()).collect();
        let fmt = DatasetError::Format;
        let views = vec![
            ("trajectories", TensorView::new(Dtype::F32, vec![n, self.horizon, 2], &traj).map_err(fmt)?),
            ("start", TensorView::new(Dtype::F32, vec![n, 2], &start).map_err(fmt)?),
            ("goal", TensorView::new(Dtype::F32, vec![n, 2], &goal).map_err(fmt)?),
            ("context", TensorView::new(Dtype::I64, vec![n], &ctx).map_err(fmt)?),
        ];
        safetensors::serialize(views, Some(metadata)).map_err(fmt)
    }

    /// Reads a dataset from safetensors bytes (checking names, dtypes and shapes).
    pub fn from_safetensors(bytes: &[u8]) -> Result<Self, DatasetError> {
        let st = safetensors::SafeTensors::deserialize(bytes).map_err(DatasetError::Format)?;
        let wrong = |name, t: &TensorView, expected_dtype, expected| DatasetError::TensorShape {
            name,
            expected_dtype,
            expected,
            found_dtype: format!("{:?}", t.dtype()),
            found: t.shape().to_vec(),
        };
        let get = |name: &'static str, dtype: Dtype, expected: &'static str, ok: &dyn Fn(&[usize]) -> bool| {
            let t = st.tensor(name).map_err(|_| DatasetError::MissingTensor { name })?;
            let dtype_name = if dtype == Dtype::F32 { "F32" } else { "I64" };
            if t.dtype() != dtype || !ok(t.shape()) {
                return Err(wrong(name, &t, dtype_name, expected));
            }
            Ok(t)
        };
        let traj = get("trajectories", Dtype::F32, "[N, H, 2]", &|s| s.len() == 3 && s[2] == 2)?;
        let (n, horizon) = (traj.shape()[0], traj.shape()[1]);
        let pairs = |b: &[u8]| -> Vec<[f32; 2]> {
            b.chunks_exact(8)
                .map(|c| [f32::from_le_bytes([c[0], c[1], c[2], c[3]]), f32::from_le_bytes([c[4], c[5], c[6], c[7]])])
                .collect()
        };
        let start = get("start", Dtype::F32, "[N, 2]", &|s| s == [n, 2])?;
        let goal = get("goal", Dtype::F32, "[N, 2]", &|s| s == [n, 2])?;
        let ctx = get("context", Dtype::I64, "[N]", &|s| s == [n])?;
        let points = pairs(traj.data());
        if let Some(i) = points.iter().position(|p| !p.iter().all(|x| x.is_finite())) {
            return Err(DatasetError::NonFinite { trajectory: i / horizon.max(1) });
        }
        Ok(Dataset {
            horizon,
            points,
            start: pairs(start.data()),
            goal: pairs(goal.data()),
            context: ctx.data().chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().unwrap_or([0; 8]))).collect(),
        })
    }
}
