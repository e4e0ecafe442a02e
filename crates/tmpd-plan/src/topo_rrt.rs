//! Topo-RRT (paper Sec. V-A): an RRT from the robot's position whose extensions are pruned when
//! the tether of history ∪ branch would wind `≥ W_th` around an obstacle.
//!
//! Windings add over concatenation and the taut tether has the history's winding, so each node
//! keeps the winding vector of its branch and the veto is `max |W_hist + W_branch| < W_th`: exact,
//! with no taut tether computed in the loop. A tether length budget and the capstan veto are
//! checked lazily, on the branches that reach the goal: each node's bounds on its tether's length
//! and wrap angle are made when a branch through it is first checked and kept for the next (its
//! tether read only where the bounds from the last reading up the branch cannot keep it within
//! the limits), and the first node where the tether breaks either is pruned with its subtree
//! (every branch through it breaks it there) as the tree grows on.

use crate::planner::{SpaceCache, bound_after, bounds_hold, check_capstan, check_tether_length, with_slack};
use crate::rrt_connect::sample_in_bounds;
use crate::tree::{Tree, steer};
use crate::{PlanError, PlanOutcome, PlanRequest, PlanStats, Planner, StopCondition};
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};
use tmpd_geom::Vec2;
use tmpd_topo::{CapstanVeto, DEFAULT_THRESHOLD, TetherState, Veto, VetoMode, add_segment_winding, within_limits};

/// Topo-RRT parameters; defaults from the paper and its code.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TopoRrtConfig {
    /// Extension length.
    pub step: f64,
    /// Probability of sampling the goal.
    pub goal_bias: f64,
    /// Iterations per tree.
    pub iterations: usize,
    /// New trees after a failed one.
    pub restarts: usize,
    /// Tangle threshold `W_th`.
    pub threshold: f64,
    /// When the veto is checked. Every node of the tree is checked as it is added, which is
    /// [`VetoMode::Along`] exactly (vertex checks are exact: [`tmpd_topo::max_abs_winding_along`]);
    /// `end` prunes the same way (today's planner, stricter than the paper's end check), so both
    /// give the same paths.
    pub veto: VetoMode,
    /// Tether length budget (`None`: none): the taut tether of history ∪ every prefix of the path
    /// stays within it. Checked at every vertex of a branch that reaches the goal (each node's
    /// bounds made once, on the first branch through it, and its tether read only where they do
    /// not suffice); the first node over the budget is
    /// pruned with its subtree. (A veto at the goal alone, without the pruning, fails: the one
    /// tree reaches the goal's region by one class only.)
    pub tether_length: Option<f64>,
    /// The capstan (snag) veto (`None`: none, the paper's): `e^{μθ} < max_ratio` at every vertex,
    /// checked and pruned like the length budget.
    pub capstan: Option<CapstanVeto>,
}

impl Default for TopoRrtConfig {
    fn default() -> Self {
        Self {
            step: 0.05,
            goal_bias: 0.1,
            iterations: 50_000,
            restarts: 20,
            threshold: DEFAULT_THRESHOLD,
            veto: VetoMode::End,
            tether_length: None,
            capstan: None,
        }
    }
}

/// The Topo-RRT planner.
#[derive(Debug, Default)]
pub struct TopoRrt {
    /// Parameters.
    pub cfg: TopoRrtConfig,
    space: SpaceCache,
}

impl TopoRrt {
    /// A planner with these parameters.
    pub fn new(cfg: TopoRrtConfig) -> Self {
        Self { cfg, space: SpaceCache::default() }
    }
}

impl Planner for TopoRrt {
    fn name(&self) -> &'static str {
        "topo-rrt"
    }

    fn settings(&self) -> serde_json::Value {
        serde_json::to_value(&self.cfg).unwrap_or_default()
    }

    fn plan(&mut self, req: &PlanRequest, stop: &StopCondition, rng: &mut dyn Rng) -> Result<PlanOutcome, PlanError> {
        req.validate()?;
        crate::planner::check_positive("step", self.cfg.step, false)?;
        crate::planner::check_positive("threshold", self.cfg.threshold, true)?;
        let bias = self.cfg.goal_bias;
        if !(0.0..=1.0).contains(&bias) {
            return Err(PlanError::InvalidSetting {
                field: "goal_bias",
                value: bias,
                expected: "a probability in [0, 1]",
            });
        }
        check_tether_length("tether_length", self.cfg.tether_length, req)?;
        check_capstan(["capstan.mu", "capstan.max_ratio"], self.cfg.capstan)?;
        let clock = stop.start();
        let centers: Vec<Vec2> = req.scene.obstacles.iter().map(|o| o.shape.center()).collect();
        let m = centers.len();
        let base = req.tether.map_or_else(|| vec![0.0; m], |t| t.winding().to_vec());
        let (r, veto, step) = (req.robot_radius, Veto::new(self.cfg.threshold), self.cfg.step);
        let mut it = 0;
        let mut w = vec![0.0; m];
        let (limit, capstan) = (self.cfg.tether_length, self.cfg.capstan);
        let checked = limit.is_some() || capstan.is_some();
        for restart in 0..=self.cfg.restarts {
            let mut tree = Tree::new(req.start);
            let mut wind: Vec<f64> = vec![0.0; m]; // node-major winding vectors of the branches
            // Under a length budget or a capstan veto, per node: its tether where one was read,
            // and bounds on its length and wrap angle (infinite: not checked yet).
            let mut tethers: Vec<Option<TetherState>> = Vec::new();
            let mut bounds: Vec<(f64, f64)> = Vec::new();
            if checked {
                let root = self.space.search_tether(req)?;
                bounds.push(with_slack(root.length_and_wrap()));
                tethers.push(Some(root));
            }
            for _ in 0..self.cfg.iterations {
                if clock.should_stop(it) {
                    return Err(PlanError::Timeout { best: None, iterations: it, time_s: clock.elapsed_s() });
                }
                it += 1;
                let q =
                    if rng.random_bool(self.cfg.goal_bias) { req.goal } else { sample_in_bounds(req.scene, r, rng) };
                let n = tree.nearest(q);
                let from = tree.point(n);
                let to = steer(from, q, step);
                if !req.scene.segment_is_free(from, to, r) {
                    continue;
                }
                w.copy_from_slice(&wind[n * m..(n + 1) * m]);
                add_segment_winding(from, to, &centers, &mut w);
                if !veto.allows_sum(&base, &w) {
                    continue;
                }
                let i = tree.add(to, n);
                wind.extend_from_slice(&w);
                if checked {
                    tethers.push(None);
                    bounds.push((f64::INFINITY, f64::INFINITY));
                }
                if to.dist(req.goal) <= step && req.scene.segment_is_free(to, req.goal, r) {
                    add_segment_winding(to, req.goal, &centers, &mut w);
                    if !veto.allows_sum(&base, &w)
                        || checked && !branch_within(&mut tree, &mut tethers, &mut bounds, i, req, limit, capstan)?
                    {
                        continue;
                    }
                    let mut path = tree.path_to(i);
                    if to != req.goal {
                        path.push(req.goal);
                    }
                    let stats =
                        PlanStats { restarts: Some(restart), ..PlanStats::search(clock.elapsed_s(), it, tree.len()) };
                    return Ok(PlanOutcome { path, stats, tangle_free: Some(true) });
                }
            }
        }
        Err(PlanError::TreesExhausted { trees: self.cfg.restarts + 1, iterations_per_tree: self.cfg.iterations })
    }
}

/// Whether the tether keeps within the limits at every node of the branch to node `i` and after
/// the move on to the goal. Nodes not checked yet get bounds from their parents' and the move
/// ([`bound_after`]), and a reading where those cannot keep them within the limits; the first
/// node over a limit is pruned with its subtree (`false`).
fn branch_within(
    tree: &mut Tree,
    tethers: &mut [Option<TetherState>],
    bounds: &mut [(f64, f64)],
    i: usize,
    req: &PlanRequest,
    limit: Option<f64>,
    capstan: Option<CapstanVeto>,
) -> Result<bool, PlanError> {
    let allows = |lw: (f64, f64)| within_limits(limit, capstan, lw);
    let bounded = tethers[0].as_ref().is_some_and(bounds_hold);
    let bound_allows = |bound: (f64, f64)| bounded && allows(bound);
    let r = req.robot_radius;
    let after = |from: Vec2, to: Vec2, bound: (f64, f64)| {
        bound_after(bound, from.dist(to), req.scene.segment_sdf(from, to, r).0 + r)
    };
    let branch = tree.branch(i);
    // The root's bounds are its reading's: known.
    let known = branch.iter().rposition(|&k| bounds[k].0.is_finite()).unwrap_or(0);
    for w in known + 1..branch.len() {
        let (parent, k) = (branch[w - 1], branch[w]);
        let bound = after(tree.point(parent), tree.point(k), bounds[parent]);
        if bound_allows(bound) {
            // Unit tests read every node anyway, to see that the bounds hold.
            #[cfg(test)]
            crate::planner::bound_cases::TOPO_RRT.spared(read_node(tree, tethers, &branch[..=w])?, bound);
            bounds[k] = bound;
            continue;
        }
        let read = read_node(tree, tethers, &branch[..=w])?;
        #[cfg(test)]
        crate::planner::bound_cases::TOPO_RRT.read(!allows(read));
        if !allows(read) {
            tree.prune(k);
            return Ok(false);
        }
        bounds[k] = with_slack(read);
    }
    if bound_allows(after(tree.point(i), req.goal, bounds[i])) {
        return Ok(true);
    }
    read_node(tree, tethers, &branch)?;
    let mut t = tethers[i].as_ref().expect("just read").search_copy();
    t.extend(&[req.goal])?;
    Ok(allows(t.length_and_wrap()))
}

/// Reads the tether of the last node of `branch` (root first), made from the nearest node up
/// the branch that has one, and keeps it.
fn read_node(tree: &Tree, tethers: &mut [Option<TetherState>], branch: &[usize]) -> Result<(f64, f64), PlanError> {
    let last = branch.len() - 1;
    let from = branch.iter().rposition(|&k| tethers[k].is_some()).expect("the root has a tether");
    if from < last {
        let mut t = tethers[branch[from]].as_ref().expect("just found").search_copy();
        let points: Vec<Vec2> = branch[from + 1..].iter().map(|&k| tree.point(k)).collect();
        t.extend(&points)?;
        tethers[branch[last]] = Some(t);
    }
    Ok(tethers[branch[last]].as_ref().expect("just made").length_and_wrap())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::bound_cases;
    use rand::SeedableRng;

    #[test]
    fn the_bounds_that_spare_a_reading_hold() {
        // Every node the bounds keep within the limits is read all the same (`branch_within`
        // under `cfg(test)`) and must be within its bounds, so the search is the one that reads
        // every node.
        let mut plans = 0;
        for (i, case) in bound_cases::cases(12).iter().enumerate() {
            let cfg =
                TopoRrtConfig { tether_length: Some(case.budget), capstan: Some(case.capstan), ..Default::default() };
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(i as u64);
            plans +=
                usize::from(TopoRrt::new(cfg).plan(&case.request(0.02), &StopCondition::time(60.0), &mut rng).is_ok());
        }
        assert!(plans >= 6, "{plans} of 12 searches found a path");
        bound_cases::TOPO_RRT.assert_exercised(100, 5);
    }
}
