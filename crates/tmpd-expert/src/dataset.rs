//! The expert dataset (MPD): contexts of start/goal pairs, each with expert trajectories, stored as
//! safetensors (`trajectories` [N, H, 2] f32, `start` [N, 2] f32, `goal` [N, 2] f32, `context` [N]
//! i64), so that `safetensors.numpy.load_file` opens it in one line.

use crate::{ExpertConfig, ExpertReject, expert_trajectory};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safetensors::tensor::{Dtype, TensorView};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use tmpd_geom::{Scene, Vec2, derive_seed};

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

/// Generates context `index` of a run seeded with `seed`; it depends on nothing else, so contexts
/// can run in any order, on any number of threads, and be resumed.
pub fn generate_context(scene: &Scene, cfg: &DataConfig, seed: u64, index: usize) -> ContextData {
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, index as u64));
    let r = cfg.expert.robot_radius;
    let (lo, hi) = (scene.bounds.min, scene.bounds.max);
    let mut rejections = Rejections::default();
    let components = Components::new(scene, r);
    loop {
        let mut sample = || loop {
            let p = Vec2::new(rng.random_range(lo.x..=hi.x), rng.random_range(lo.y..=hi.y));
            if scene.point_is_free(p, r) {
                break p;
            }
        };
        let start = sample();
        let goal = sample();
        if start.dist(goal) <= cfg.min_start_goal_distance || !components.connected(start, goal) {
            continue;
        }
        let mut trajectories = Vec::with_capacity(cfg.per_context);
        for _ in 0..cfg.attempts_per_pair {
            match expert_trajectory(scene, start, goal, &cfg.expert, &mut rng) {
                Ok(t) => trajectories.push(t),
                Err(ExpertReject::NoRrtPath) => rejections.no_rrt_path += 1,
                Err(ExpertReject::Collision) => rejections.collision += 1,
            }
            if trajectories.len() == cfg.per_context {
                return ContextData { index, start, goal, trajectories, rejections };
            }
        }
        rejections.replaced_pairs += 1;
    }
}

/// Connected components of the free space on a grid: a start/goal pair in two different pockets
/// would cost `attempts_per_pair` failed RRT runs (at a 0.05 clearance dense2d splits into several
/// pockets). Only a filter: the expert still checks every trajectory exactly.
struct Components {
    n: usize,
    lo: Vec2,
    cell: Vec2,
    /// Component label of each cell; 0 = blocked.
    label: Vec<u32>,
}

impl Components {
    const CELLS: usize = 200;

    fn new(scene: &Scene, r: f64) -> Self {
        let n = Self::CELLS;
        let (lo, hi) = (scene.bounds.min, scene.bounds.max);
        let cell = Vec2::new((hi.x - lo.x) / n as f64, (hi.y - lo.y) / n as f64);
        let centre = |i: usize, j: usize| Vec2::new(lo.x + (i as f64 + 0.5) * cell.x, lo.y + (j as f64 + 0.5) * cell.y);
        let free: Vec<bool> = (0..n * n).map(|k| scene.point_is_free(centre(k % n, k / n), r)).collect();
        let mut label = vec![0u32; n * n];
        let mut next = 0;
        for seed in 0..n * n {
            if !free[seed] || label[seed] != 0 {
                continue;
            }
            next += 1;
            let mut stack = vec![seed];
            label[seed] = next;
            while let Some(k) = stack.pop() {
                let (i, j) = (k % n, k / n);
                let neighbours =
                    [(i > 0, k.wrapping_sub(1)), (i + 1 < n, k + 1), (j > 0, k.wrapping_sub(n)), (j + 1 < n, k + n)];
                for (ok, m) in neighbours {
                    if ok && free[m] && label[m] == 0 {
                        label[m] = next;
                        stack.push(m);
                    }
                }
            }
        }
        Self { n, lo, cell, label }
    }

    fn label_of(&self, p: Vec2) -> u32 {
        let idx = |v: f64, lo: f64, c: f64| (((v - lo) / c).floor().max(0.0) as usize).min(self.n - 1);
        self.label[idx(p.y, self.lo.y, self.cell.y) * self.n + idx(p.x, self.lo.x, self.cell.x)]
    }

    /// Whether `a` and `b` lie in one component (false when either's cell is blocked).
    fn connected(&self, a: Vec2, b: Vec2) -> bool {
        let la = self.label_of(a);
        la != 0 && la == self.label_of(b)
    }
}

/// Errors reading a dataset file.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// Not a safetensors file.
    #[error("not a valid safetensors file: {0}")]
    Format(String),
    /// A tensor is missing or has the wrong dtype or shape.
    #[error("tensor '{name}': {message}")]
    Tensor {
        /// Tensor name.
        name: String,
        /// What is wrong.
        message: String,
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
        let fmt = |e: safetensors::SafeTensorError| DatasetError::Format(e.to_string());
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
        let st = safetensors::SafeTensors::deserialize(bytes).map_err(|e| DatasetError::Format(e.to_string()))?;
        let get = |name: &str, dtype: Dtype, rank: usize| {
            let t =
                st.tensor(name).map_err(|_| DatasetError::Tensor { name: name.into(), message: "missing".into() })?;
            if t.dtype() != dtype || t.shape().len() != rank {
                return Err(DatasetError::Tensor {
                    name: name.into(),
                    message: format!("expected {dtype:?} of rank {rank}, got {:?} {:?}", t.dtype(), t.shape()),
                });
            }
            Ok(t)
        };
        let traj = get("trajectories", Dtype::F32, 3)?;
        let (n, horizon) = (traj.shape()[0], traj.shape()[1]);
        if traj.shape()[2] != 2 {
            return Err(DatasetError::Tensor {
                name: "trajectories".into(),
                message: "last dimension must be 2".into(),
            });
        }
        let pairs = |b: &[u8]| -> Vec<[f32; 2]> {
            b.chunks_exact(8)
                .map(|c| [f32::from_le_bytes([c[0], c[1], c[2], c[3]]), f32::from_le_bytes([c[4], c[5], c[6], c[7]])])
                .collect()
        };
        let start = get("start", Dtype::F32, 2)?;
        let goal = get("goal", Dtype::F32, 2)?;
        let ctx = get("context", Dtype::I64, 1)?;
        for (name, t, shape) in [("start", &start, vec![n, 2]), ("goal", &goal, vec![n, 2]), ("context", &ctx, vec![n])]
        {
            if t.shape() != shape.as_slice() {
                return Err(DatasetError::Tensor {
                    name: name.into(),
                    message: format!("expected shape {shape:?}, got {:?}", t.shape()),
                });
            }
        }
        let points = pairs(traj.data());
        if points.iter().flatten().any(|x| !x.is_finite()) {
            return Err(DatasetError::Tensor {
                name: "trajectories".into(),
                message: "contains non-finite values".into(),
            });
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

#[cfg(test)]
mod tests {
    use super::*;
    use tmpd_geom::{Bounds, Obstacle};

    #[test]
    fn components_separate_the_pockets_of_a_wall() {
        // A wall across the middle, its gap too narrow for a robot of radius 0.05 but not 0.02.
        let scene = Scene {
            bounds: Bounds { min: Vec2::new(-1.0, -1.0), max: Vec2::new(1.0, 1.0) },
            obstacles: vec![
                Obstacle::rect(Vec2::new(-0.53, 0.0), Vec2::new(0.5, 0.05)),
                Obstacle::rect(Vec2::new(0.53, 0.0), Vec2::new(0.5, 0.05)),
            ],
            name: None,
            source: None,
        };
        let (below, above) = (Vec2::new(0.3, -0.6), Vec2::new(-0.3, 0.6));
        assert!(!Components::new(&scene, 0.05).connected(below, above));
        assert!(Components::new(&scene, 0.02).connected(below, above));
        assert!(Components::new(&scene, 0.05).connected(below, Vec2::new(-0.8, -0.9)));
        assert!(!Components::new(&scene, 0.05).connected(below, Vec2::new(0.0, 0.0)), "a blocked cell");
    }
}
