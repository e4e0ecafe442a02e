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
//! (every branch through it breaks it there) as the tree grows on. Under the capstan veto the
//! wrap angle is not bounded but known down a branch: the contacts of the root's tether (or of
//! the last reading) are followed move by move ([`ContactStacks`]), so most branches are checked
//! with no reading past the root, and with it no walk of the tether through the triangulation.
//!
//! Once a branch has failed that check, the tree checks each node as it adds it (and drops the
//! ones refused), and an extension the limits refuse is tried once more from the nearest node of
//! another class, drawn at random. Classes are told apart by the integer winding vector of the
//! loop a branch closes with the segment back to the root ([`Classes`]; coarser than the homotopy
//! class, which suffices for the retry). Without that a region the tree reached first by a class
//! that cannot go on stays its own: the nearest node to every sample beyond is that class's, and
//! the class that could go on (one that unwinds first, say) never grows through. Without a budget
//! or a capstan veto, or until a check fails, the tree is the paper's.

use crate::planner::{SpaceCache, TetherBounds, TetherLimits, audit, check_capstan, check_tether_length};
use crate::rrt_connect::sample_in_bounds;
use crate::tree::{Tree, steer};
use crate::{PlanError, PlanOutcome, PlanRequest, PlanStats, Planner, StopCondition};
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use tmpd_geom::Vec2;
use tmpd_topo::{
    CapstanVeto, Contact, ContactStacks, DEFAULT_THRESHOLD, Followed, SearchTether, TautReading, TetherState, Veto,
    VetoMode, add_segment_winding,
};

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
    /// not suffice); the first node over the budget is pruned with its subtree, and from then on
    /// every node is checked as it is added and dropped if over (module docs). (A veto at the
    /// goal alone, without the pruning, fails: the one tree reaches the goal's region by one class
    /// only.)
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
        // The root's tether: the request's (read, and copied only where a branch is read), or
        // without one a tether at the start.
        let own_root = match (checked, req.tether) {
            (true, None) => Some(TetherState::new(self.space.get(req.scene)?, req.start)?),
            _ => None,
        };
        let root = if checked { req.tether.or(own_root.as_ref()) } else { None };
        // The root's bounds and, under the capstan veto, its contacts, to follow down the
        // branches checked.
        let (root_bounds, root_follow) = match root {
            Some(t) => {
                let (reading, contacts) =
                    if capstan.is_some() { t.reading_and_contacts() } else { (t.reading(), None) };
                let follow = capstan.map(|_| {
                    let mut stacks = ContactStacks::new(t.anchor());
                    let followed = contacts.and_then(|c| stacks.start(t.space(), &c, t.end()));
                    (stacks, followed)
                });
                (Some((TetherBounds::read(reading), TetherLimits::new(limit, capstan, t.space()))), follow)
            }
            None => (None, None),
        };
        for restart in 0..=self.cfg.restarts {
            let mut tree = Tree::new(req.start);
            let mut wind: Vec<f64> = vec![0.0; m]; // node-major winding vectors of the branches
            // Under a length budget or a capstan veto, by node: its tether where one was kept, and
            // bounds on its length and wrap angle where it was checked (few nodes are).
            let mut checks = root.zip(root_bounds).map(|(t, (b, l))| BranchChecks::new(t, b, l, root_follow.clone()));
            // Once a branch has failed the check: the nodes by class, and each node is checked
            // as it is added.
            let mut classes: Option<Classes> = None;
            for _ in 0..self.cfg.iterations {
                if clock.should_stop(it) {
                    return Err(PlanError::Timeout { best: None, iterations: it, time_s: clock.elapsed_s() });
                }
                it += 1;
                let q =
                    if rng.random_bool(self.cfg.goal_bias) { req.goal } else { sample_in_bounds(req.scene, r, rng) };
                // Once checks are eager, a refused extension is retried from another class (module
                // docs).
                let mut n = tree.nearest(q);
                let mut retry = classes.is_some();
                let node = loop {
                    let from = tree.point(n);
                    let to = steer(from, q, step);
                    let clearance = req.scene.segment_clearance(from, to, r);
                    if clearance < 0.0 {
                        break None;
                    }
                    w.copy_from_slice(&wind[n * m..(n + 1) * m]);
                    add_segment_winding(from, to, &centers, &mut w);
                    if !veto.allows_sum(&base, &w) {
                        break None;
                    }
                    let i = tree.add(to, n);
                    wind.extend_from_slice(&w);
                    let Some(c) = &mut checks else { break Some(i) };
                    c.push_node(clearance + r);
                    let Some(classes) = &mut classes else { break Some(i) };
                    if c.node_within(&mut tree, i)? {
                        classes.add(&tree, &wind, &centers, i);
                        break Some(i);
                    }
                    // Refused nodes go: kept pruned, each would lengthen every nearest-node scan.
                    tree.pop();
                    wind.truncate(i * m);
                    c.pop_node();
                    match retry.then(|| classes.nearest_in_another(&tree, n, q, rng)).flatten() {
                        Some(k) => (n, retry) = (k, false),
                        None => break None,
                    }
                };
                let Some(i) = node else { continue };
                let to = tree.point(i);
                let onward =
                    if to.dist(req.goal) <= step { req.scene.segment_clearance(to, req.goal, r) } else { -1.0 };
                if onward >= 0.0 {
                    add_segment_winding(to, req.goal, &centers, &mut w);
                    if !veto.allows_sum(&base, &w) {
                        continue;
                    }
                    if let Some(c) = &mut checks
                        && !c.branch_within(&mut tree, i, onward + r, req.goal)?
                    {
                        classes.get_or_insert_with(|| Classes::new(&tree, &wind, &centers));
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

/// The nodes of a tree by the class of their branches: the class of a branch from the root to `x`
/// is the winding vector of the loop it closes with the segment from `x` back to the root, an
/// integer per obstacle.
struct Classes {
    ids: HashMap<Vec<i64>, usize>,
    members: Vec<Vec<usize>>,
    /// Per node, its class (`usize::MAX`: not classed, a node pruned before the classes were made).
    of: Vec<usize>,
}

impl Classes {
    /// Classes every node of the tree not pruned (`wind`: the branches' winding vectors,
    /// node-major).
    fn new(tree: &Tree, wind: &[f64], centers: &[Vec2]) -> Self {
        let mut c = Self { ids: HashMap::new(), members: Vec::new(), of: Vec::new() };
        for i in 0..tree.len() {
            if tree.point(i).x.is_finite() {
                c.add(tree, wind, centers, i);
            }
        }
        c
    }

    /// Classes node `i`.
    fn add(&mut self, tree: &Tree, wind: &[f64], centers: &[Vec2], i: usize) {
        let m = centers.len();
        let mut loop_winding = wind[i * m..(i + 1) * m].to_vec();
        add_segment_winding(tree.point(i), tree.point(0), centers, &mut loop_winding);
        let key: Vec<i64> = loop_winding.iter().map(|w| w.round() as i64).collect();
        let next = self.members.len();
        let id = *self.ids.entry(key).or_insert(next);
        if id == next {
            self.members.push(Vec::new());
        }
        self.members[id].push(i);
        self.of.resize(i + 1, usize::MAX);
        self.of[i] = id;
    }

    /// The node nearest to `q` in a class other than node `n`'s, the class drawn uniformly from
    /// those with a node left (not pruned).
    fn nearest_in_another(&self, tree: &Tree, n: usize, q: Vec2, rng: &mut dyn Rng) -> Option<usize> {
        let own = self.of.get(n).copied();
        let live = |id: &usize| Some(*id) != own && self.members[*id].iter().any(|&k| tree.point(k).x.is_finite());
        let ids: Vec<usize> = (0..self.members.len()).filter(live).collect();
        if ids.is_empty() {
            return None;
        }
        let id = ids[rng.random_range(0..ids.len())];
        let d = |k: &usize| tree.point(*k).dist(q);
        self.members[id].iter().filter(|k| d(k).is_finite()).min_by(|a, b| d(a).total_cmp(&d(b))).copied()
    }
}

/// The tethers and bounds of the nodes of one tree that a check has reached.
struct BranchChecks<'a> {
    /// The root's tether.
    root: &'a TetherState,
    limits: TetherLimits,
    /// The tethers kept, the root's aside.
    tethers: HashMap<usize, SearchTether>,
    /// Per node, how far the move into it keeps from every obstacle (the tree checked it free),
    /// and where it was checked, its check's index in `checked`.
    nodes: Vec<NodeCheck>,
    /// The checks made: a node's bounds and, under the capstan veto, its tether followed where
    /// it was (few nodes are checked, and a check is large).
    checked: Vec<(TetherBounds, Option<Followed>)>,
    /// Under the capstan veto, the contacts followed ([`ContactStacks`]: the wrap of a node whose
    /// parent's was followed is known, not bounded, and a reading is then rarely needed).
    stacks: Option<ContactStacks>,
}

/// A node's record in [`BranchChecks`].
#[derive(Clone, Copy)]
struct NodeCheck {
    clearance: f64,
    /// `NOT`: not checked.
    checked: u32,
}

const NOT: u32 = u32::MAX;

impl<'a> BranchChecks<'a> {
    fn new(
        root: &'a TetherState,
        bounds: TetherBounds,
        limits: TetherLimits,
        follow: Option<(ContactStacks, Option<Followed>)>,
    ) -> Self {
        let (stacks, followed) = follow.map_or((None, None), |(s, f)| (Some(s), f));
        Self {
            root,
            limits,
            tethers: HashMap::new(),
            nodes: vec![NodeCheck { clearance: f64::INFINITY, checked: 0 }],
            checked: vec![(bounds, followed)],
            stacks,
        }
    }

    /// A node added to the tree, its move `clearance` from every obstacle.
    fn push_node(&mut self, clearance: f64) {
        self.nodes.push(NodeCheck { clearance, checked: NOT });
    }

    /// The last node added removed.
    fn pop_node(&mut self) {
        self.nodes.pop();
    }

    /// The bounds after node `k`'s (the move from its point `from` to `to`, `clearance` from
    /// every obstacle), and the tether there followed where `k`'s was.
    fn bound_after(&mut self, k: usize, from: Vec2, to: Vec2, clearance: f64) -> (TetherBounds, Option<Followed>) {
        let (bound, followed) = &self.checked[self.nodes[k].checked as usize];
        if let Some((f, stacks)) = followed.as_ref().zip(self.stacks.as_mut())
            && let Some(g) = stacks.follow(self.root.space(), f, to)
        {
            return (bound.with_followed(from.dist(to), g.wrap(), stacks.last_piece(&g)), Some(g));
        }
        (bound.after(from, to, clearance), None)
    }

    /// Starts following the tether read at a node at `x` from its contacts.
    fn follow_read(&mut self, contacts: Option<Vec<Contact>>, x: Vec2) -> Option<Followed> {
        let stacks = self.stacks.as_mut()?;
        stacks.start(self.root.space(), &contacts?, x)
    }

    /// Whether the tether keeps within the limits at every node of the branch to node `i` and
    /// after the move on to the goal, `onward` from every obstacle. Nodes not checked yet get
    /// bounds from their parents' and the move ([`TetherBounds`]), and a reading where those
    /// cannot keep them within the limits; the first node over a limit is pruned with its subtree
    /// (`false`). The readings come from one tether moved down the branch ([`BranchTether`]),
    /// kept at the last node it reached.
    fn branch_within(&mut self, tree: &mut Tree, i: usize, onward: f64, goal: Vec2) -> Result<bool, PlanError> {
        let branch = tree.branch(i);
        let mut work = BranchTether::new(self.stacks.is_some());
        if !self.nodes_within(tree, &branch, &mut work)? {
            return Ok(false); // the tether read last is at the node pruned
        }
        let (mut bound, _) = self.bound_after(i, tree.point(i), goal, onward);
        let read = || work.read(tree, self.root, &self.tethers, &branch, Some(goal));
        let within = self.limits.check(&mut bound, &audit::TOPO_RRT, read)?;
        work.keep(&mut self.tethers);
        Ok(within)
    }

    /// Whether the tether keeps within the limits at node `i`, just added, and every node above
    /// it not checked yet; the first node over a limit is pruned with its subtree.
    fn node_within(&mut self, tree: &mut Tree, i: usize) -> Result<bool, PlanError> {
        let mut work = BranchTether::new(self.stacks.is_some());
        let within = self.nodes_within(tree, &tree.branch(i), &mut work)?;
        // Every node may be read here: a tether kept at each would take a sleeve per node.
        if within && work.extended >= KEEP_EVERY {
            work.keep(&mut self.tethers);
        }
        Ok(within)
    }

    /// Gives bounds to the nodes of `branch` (root first) below the last that has them, reading
    /// where the bounds cannot keep a node within the limits; prunes the first node over a limit
    /// with its subtree (`false`).
    fn nodes_within(&mut self, tree: &mut Tree, branch: &[usize], work: &mut BranchTether) -> Result<bool, PlanError> {
        let (limits, root) = (self.limits, self.root);
        // The root's bounds are its reading's: known.
        let known = branch.iter().rposition(|&k| self.nodes[k].checked != NOT).unwrap_or(0);
        for w in known + 1..branch.len() {
            let (parent, k) = (branch[w - 1], branch[w]);
            let to = tree.point(k);
            let (mut bound, followed) = self.bound_after(parent, tree.point(parent), to, self.nodes[k].clearance);
            let read = || work.read(tree, root, &self.tethers, &branch[..=w], None);
            let (within, read) = limits.check_reading(&mut bound, &audit::TOPO_RRT, read)?;
            let contacts = work.contacts.take();
            if !within {
                tree.prune(k);
                return Ok(false);
            }
            let followed = if read { self.follow_read(contacts, to) } else { followed };
            self.checked.push((bound, followed));
            self.nodes[k].checked = (self.checked.len() - 1) as u32;
        }
        Ok(true)
    }
}

/// A tether moved down one branch: a copy of the nearest node's up the branch that has one,
/// extended node by node as far as a node is read (one copy per branch checked, not one per node
/// read).
struct BranchTether {
    /// The node it has reached, and the tether.
    at: Option<(usize, SearchTether)>,
    /// The points it was extended by since it was copied.
    extended: usize,
    /// Whether a node's reading also takes its tether's contacts (to follow them on), and those
    /// of the last node read.
    want_contacts: bool,
    contacts: Option<Vec<Contact>>,
}

/// Once every node is checked as it is added, a node's tether is kept only where it was extended
/// by this many points or more since the copy it was made from.
const KEEP_EVERY: usize = 8;

impl BranchTether {
    fn new(want_contacts: bool) -> Self {
        Self { at: None, extended: 0, want_contacts, contacts: None }
    }

    /// Reads the tether of the last node of `branch` (root first), or with `onward`, of that node
    /// moved on to it (the tether stays at the node). Where every move since the tether it starts
    /// from stays in that tether's last triangle, it reads that one there (no copy, no extension).
    fn read(
        &mut self,
        tree: &Tree,
        root: &TetherState,
        tethers: &HashMap<usize, SearchTether>,
        branch: &[usize],
        onward: Option<Vec2>,
    ) -> Result<TautReading, PlanError> {
        let last = branch[branch.len() - 1];
        let x = onward.unwrap_or(tree.point(last));
        // Where the tether starts: the one moved down the branch so far, else the nearest kept
        // up the branch (`None`: the root's).
        let (from, kept) = match &self.at {
            Some((at, _)) => (branch.iter().position(|k| k == at).expect("the tether is on the branch"), None),
            None => {
                let kept = branch.iter().rposition(|k| tethers.contains_key(k));
                (kept.unwrap_or(0), kept)
            }
        };
        let held =
            |holds: &dyn Fn(Vec2) -> bool| branch[from + 1..].iter().map(|&k| tree.point(k)).chain(onward).all(holds);
        // With its contacts where a node's reading is to be followed on.
        let want = self.want_contacts && onward.is_none();
        let shortcut = match (&self.at, kept) {
            (Some((_, t)), _) => held(&|p| t.holds(p)).then(|| t.reading_at_with(x, want)),
            (None, Some(k)) => {
                let t = &tethers[&branch[k]];
                held(&|p| t.holds(p)).then(|| t.reading_at_with(x, want))
            }
            (None, None) => held(&|p| root.holds(p)).then(|| root.reading_at_with(x, want)),
        };
        if let Some(Some((r, contacts))) = shortcut {
            self.contacts = contacts;
            return Ok(r);
        }
        let (at, t) = self.at.get_or_insert_with(|| match kept {
            Some(k) => (branch[k], tethers[&branch[k]].copy()),
            None => (branch[0], root.for_search()),
        });
        if *at != last {
            let points: Vec<Vec2> = branch[from + 1..].iter().map(|&k| tree.point(k)).collect();
            t.extend(&points)?;
            self.extended += points.len();
            *at = last;
        }
        match onward {
            None if want => {
                let (r, contacts) = t.reading_and_contacts();
                self.contacts = contacts;
                Ok(r)
            }
            None => Ok(t.reading()),
            Some(to) => match t.reading_at(to) {
                Some(r) => Ok(r),
                None => {
                    let mut moved = t.copy();
                    moved.extend(&[to])?;
                    Ok(moved.reading())
                }
            },
        }
    }

    /// Keeps the tether at the node it reached.
    fn keep(self, tethers: &mut HashMap<usize, SearchTether>) {
        if let Some((at, t)) = self.at {
            tethers.insert(at, t);
        }
    }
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
        audit::TOPO_RRT.assert_exercised(100, 5);
    }
}
