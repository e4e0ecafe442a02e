//! Topo-VG: the shortest path from the start to the goal whose history ∪ path is tangle-free, on
//! the tangent graph of the robot's free space ([`TangentGraph`]; after Kim, Bhattacharya & Kumar
//! 2014 on grids and Salzman & Halperin 2015 on visibility graphs).
//!
//! The search runs in the universal cover: a state is (graph vertex, winding vector of history ∪
//! path so far). Two partial paths to one vertex with different winding vectors are different
//! states — merging them by vertex alone would return the shortest path of *some* class, maybe the
//! tangled one — and with equal vectors the shorter dominates, since the veto reads the winding
//! vector only. Winding vectors of paths between the same two points differ by integers, so the
//! vector rounded far below 1 is an exact key. A* with the straight-line heuristic (consistent)
//! takes goal states off the queue in length order: the first that passes the veto is the optimum.
//! The paper's veto reads the tether at the end of the step only, so a partial path may wind past
//! the threshold and back; the search is bounded by a length cap instead (a typed error when hit).
//! Under [`VetoMode::Along`] such partial paths are pruned. Under a tether length budget, partial
//! paths whose taut tether grows past it are pruned too, and states are keyed by their exact
//! homotopy class instead: with equal classes the shorter partial path still dominates, since what
//! remains depends on the tether now and not on how it got there.

use crate::planner::{
    SpaceCache, StopClock, TetherBounds, TetherLimits, audit, check_capstan, check_tether_length,
    first_vertex_over_tether_limits,
};
use crate::tangent_graph::{QueryGraph, TangentGraph};
use crate::{PlanError, PlanOutcome, PlanRequest, PlanStats, Planner, StopCondition};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};
use std::sync::Arc;
use tmpd_geom::{Vec2, polyline_length};
use tmpd_topo::{CapstanVeto, DEFAULT_THRESHOLD, SearchTether, Veto, VetoMode, add_segment_winding};

/// Topo-VG parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TopoVgConfig {
    /// Tangle threshold `W_th`.
    pub threshold: f64,
    /// Where the veto applies: the paper's end of the step, or every instant (a partial path that
    /// reaches the threshold is pruned: winding along a straight piece is monotone, so the
    /// piece's vertices are the instants to check).
    pub veto: VetoMode,
    /// Largest angle (radians) one polygon piece of a drawn arc turns: the returned path is the
    /// arc's circumscribed polygon, longer than the arc by a factor tan(δ/2)/(δ/2) ≤ 1.0003.
    pub arc_step: f64,
    /// The search gives up on paths longer than `length_factor` × the shortest path of any class
    /// plus `length_extra`, or than walking the history back to the anchor and on to the goal,
    /// whichever is longer (a typed error then: no tangle-free path that short).
    pub length_factor: f64,
    /// See `length_factor`.
    pub length_extra: f64,
    /// Tether length budget (`None`: none): the taut tether of history ∪ every prefix of the path
    /// stays within it. States then carry their tether and are told apart by the exact homotopy
    /// key, since the taut length depends on the class, which the winding vector does not fix.
    pub tether_length: Option<f64>,
    /// The capstan (snag) veto (`None`: none, the paper's): the taut tether slides
    /// (`e^{μθ} < max_ratio`) at every vertex of the path. Carried like the length budget: the
    /// tether, hence its ratio, is a function of the state (vertex, exact class), so the search
    /// still returns the shortest path that passes.
    pub capstan: Option<CapstanVeto>,
}

impl Default for TopoVgConfig {
    fn default() -> Self {
        Self {
            threshold: DEFAULT_THRESHOLD,
            veto: VetoMode::End,
            arc_step: 0.05,
            length_factor: 3.0,
            length_extra: 2.0,
            tether_length: None,
            capstan: None,
        }
    }
}

/// The Topo-VG planner. It builds the tangent graph once per scene and radius and reuses it.
#[derive(Debug, Default)]
pub struct TopoVg {
    /// Parameters.
    pub cfg: TopoVgConfig,
    graph: Option<Arc<TangentGraph>>,
    space: SpaceCache,
}

impl TopoVg {
    /// A planner with these parameters.
    pub fn new(cfg: TopoVgConfig) -> Self {
        Self { cfg, graph: None, space: SpaceCache::default() }
    }

    fn graph_for(&mut self, scene: &tmpd_geom::Scene, radius: f64) -> Result<Arc<TangentGraph>, PlanError> {
        if let Some(g) = self.graph.as_ref().filter(|g| g.is_for(scene, radius)) {
            return Ok(g.clone());
        }
        let g = Arc::new(TangentGraph::new(scene, radius)?);
        self.graph = Some(g.clone());
        Ok(g)
    }
}

/// The length of the shortest path of any class from vertex 0 to vertex 1 (plain Dijkstra), or
/// `None` when the goal cannot be reached at all.
fn shortest_any_class(g: &QueryGraph) -> Option<f64> {
    let mut dist = vec![f64::INFINITY; g.points.len()];
    let mut heap = BinaryHeap::from([Reverse((0f64.to_bits(), 0usize))]);
    dist[0] = 0.0;
    while let Some(Reverse((d, v))) = heap.pop() {
        let d = f64::from_bits(d);
        if d > dist[v] {
            continue;
        }
        if v == 1 {
            return Some(d);
        }
        for e in &g.edges[v] {
            let nd = d + e.length;
            if nd < dist[e.to] {
                dist[e.to] = nd;
                heap.push(Reverse((nd.to_bits(), e.to)));
            }
        }
    }
    None
}

/// A search state: a vertex reached with a winding vector (stored beside, in `winding`).
struct State {
    vertex: usize,
    g: f64,
    parent: u32,
    /// Index of the edge taken from the parent's vertex.
    edge: u32,
}

/// Winding vectors are keyed at this resolution: far below the unit by which two paths between
/// the same points can differ, far above float drift.
const KEY_SCALE: f64 = 1e6;

impl Planner for TopoVg {
    fn name(&self) -> &'static str {
        "topo-vg"
    }

    fn settings(&self) -> serde_json::Value {
        serde_json::to_value(&self.cfg).unwrap_or_default()
    }

    fn plan(&mut self, req: &PlanRequest, stop: &StopCondition, _rng: &mut dyn Rng) -> Result<PlanOutcome, PlanError> {
        let best = self.plan_classes(req, stop, 1)?;
        best.into_iter().next().ok_or(PlanError::SearchExhausted { expanded: 0, states: 0 })
    }
}

impl TopoVg {
    /// The `k` shortest tangle-free paths in distinct classes, shortest first: the A* goes on after
    /// the first goal, and every goal state it takes off the queue has a winding vector of its own
    /// (classes the winding vector cannot tell apart count as one; under a length budget or a
    /// capstan veto, each has an exact class of its own). Fewer than `k` when the search runs out;
    /// an error only when it finds none.
    pub fn plan_classes(
        &mut self,
        req: &PlanRequest,
        stop: &StopCondition,
        k: usize,
    ) -> Result<Vec<PlanOutcome>, PlanError> {
        req.validate()?;
        crate::planner::check_positive("threshold", self.cfg.threshold, true)?;
        crate::planner::check_positive("arc_step", self.cfg.arc_step, false)?;
        crate::planner::check_positive("length_factor", self.cfg.length_factor, false)?;
        let limit = self.cfg.tether_length;
        check_tether_length("tether_length", limit, req)?;
        let capstan = self.cfg.capstan;
        check_capstan(["capstan.mu", "capstan.max_ratio"], capstan)?;
        let clock = stop.start();
        let graph = self.graph_for(req.scene, req.robot_radius)?;
        let q = graph.query(req.start, req.goal, self.cfg.arc_step.min(1.0));
        if clock.should_stop(0) {
            return Err(PlanError::Timeout { best: None, iterations: 0, time_s: clock.elapsed_s() });
        }
        let Some(free_length) = shortest_any_class(&q) else {
            return Err(PlanError::SearchExhausted { expanded: 0, states: q.points.len() });
        };
        // Walking the history back to the anchor unwinds every turn it made (and every instant of
        // it was allowed once), and the anchor's tether is empty: that walk and the shortest way on
        // from the anchor bound the optimum, so the cap never cuts off the only tangle-free class.
        let mut cap = self.cfg.length_factor * free_length + self.cfg.length_extra.max(0.0);
        if let Some(t) =
            req.tether.filter(|t| t.history().len() > 1 && req.scene.point_is_free(t.anchor(), req.robot_radius))
        {
            let home = graph.query(t.anchor(), req.goal, self.cfg.arc_step.min(1.0));
            if let Some(onward) = shortest_any_class(&home) {
                cap = cap.max(polyline_length(t.history()) + onward + 1e-6);
            }
        }
        let tethered = limit.is_some() || capstan.is_some();
        if tethered && k <= 1 {
            // The shortest path under the winding veto alone is the shortest under the limits too
            // where the tether keeps within them at every vertex of it (the paths that keep
            // within them are among its): that one path is checked first, and the search made
            // again with a tether per state only where it does not keep within them. No path
            // under the winding veto means none under the limits either.
            let relaxed = self.search(req, &clock, &q, cap, 1, 0, false)?;
            let path = &relaxed[0].path;
            let r = req.robot_radius;
            if first_vertex_over_tether_limits(req, &mut self.space, limit, capstan, path, r)?.is_none() {
                return Ok(relaxed);
            }
            let spent = relaxed[0].stats.iterations.unwrap_or(0);
            return self.search(req, &clock, &q, cap, k, spent, true);
        }
        self.search(req, &clock, &q, cap, k, 0, tethered)
    }

    /// The A* of [`TopoVg::plan_classes`] on the query graph `q` under the length cap `cap`, its
    /// iterations counted on from `spent`; with `tethered`, under the length budget and the
    /// capstan veto, each state carrying its tether.
    #[allow(clippy::too_many_arguments)]
    fn search(
        &mut self,
        req: &PlanRequest,
        clock: &StopClock,
        q: &QueryGraph,
        cap: f64,
        k: usize,
        spent: usize,
        tethered: bool,
    ) -> Result<Vec<PlanOutcome>, PlanError> {
        let (limit, capstan) = (self.cfg.tether_length, self.cfg.capstan);
        let veto = Veto::new(self.cfg.threshold);
        let centers: Vec<Vec2> = req.scene.obstacles.iter().map(|o| o.shape.center()).collect();
        let m = centers.len();
        let base = req.tether.map_or_else(|| vec![0.0; m], |t| t.winding().to_vec());
        // Under a length budget or a capstan veto each state carries its tether (a search copy:
        // the sleeve alone), made when the state comes off the queue rather than when it is
        // pushed: most pushed states never come off before the goal, and only then is the
        // state's exact class, hence its key, known. With a consistent heuristic, states of one
        // (vertex, class) come off in length order, so the first to come off is the shortest and
        // the rest are dropped there. The tether is read at a vertex of the path only where
        // bounds from the last reading ([`TetherBounds`]) cannot keep it within the limits.
        let mut tethers: Vec<Option<SearchTether>> = Vec::new();
        let mut bounds: Vec<TetherBounds> = Vec::new();
        let mut limits = None;
        if tethered {
            let root = self.space.search_tether(req)?;
            limits = Some(TetherLimits::new(limit, capstan, root.space()));
            bounds.push(TetherBounds::read(root.reading()));
            tethers.push(Some(root));
        }
        // The states off the queue by (vertex, winding key): paths of one class have one winding
        // vector, so only those are compared by class (a rounding that split one class over two
        // keys would only repeat work).
        let mut closed: HashMap<(usize, Box<[i64]>), Vec<u32>> = HashMap::new();
        let key = |w: &[f64]| -> Box<[i64]> { w.iter().map(|x| (x * KEY_SCALE).round() as i64).collect() };
        let h = |v: usize| q.points[v].dist(req.goal);
        let mut states = vec![State { vertex: 0, g: 0.0, parent: u32::MAX, edge: 0 }];
        let mut winding: Vec<f64> = base.clone();
        let mut best: HashMap<(usize, Box<[i64]>), u32> = HashMap::new();
        if !tethered {
            best.insert((0, key(&base)), 0);
        }
        let mut open = BinaryHeap::from([Reverse((h(0).to_bits(), 0u32))]);
        let mut w = vec![0.0; m];
        let mut it = spent;
        let mut found: Vec<PlanOutcome> = Vec::new();
        while let Some(Reverse((_, si))) = open.pop() {
            if clock.should_stop(it) {
                if !found.is_empty() {
                    return Ok(found); // the classes found so far, shortest first
                }
                return Err(PlanError::Timeout { best: None, iterations: it, time_s: clock.elapsed_s() });
            }
            let s = si as usize;
            let (v, g) = (states[s].vertex, states[s].g);
            if g.is_infinite() {
                continue; // superseded by a shorter state of the same (vertex, key)
            }
            if let Some(limits) = limits {
                if s > 0 {
                    let parent = states[s].parent as usize;
                    let e = &q.edges[states[parent].vertex][states[s].edge as usize];
                    // A state is pushed only from one that came off with its tether.
                    let Some(from) = tethers[parent].as_ref() else { continue };
                    let mut t = from.copy();
                    let (mut b, mut prev, mut allowed) = (bounds[parent], q.points[states[parent].vertex], true);
                    for &p in &e.points {
                        t.extend(&[p])?;
                        // Every point of the path is the robot's radius or more from every obstacle.
                        b = b.after(prev, p, req.robot_radius);
                        prev = p;
                        if !limits.check(&mut b, &audit::TOPO_VG, || Ok(t.reading()))? {
                            allowed = false;
                            break;
                        }
                    }
                    if !allowed {
                        continue;
                    }
                    tethers[s] = Some(t);
                    bounds[s] = b;
                }
                let same = closed.entry((v, key(&winding[s * m..(s + 1) * m]))).or_default();
                let class = |i: u32| tethers[i as usize].as_ref().map(SearchTether::sleeve);
                if same.iter().any(|&i| class(i) == class(si)) {
                    tethers[s] = None;
                    continue; // a shorter state of this (vertex, class) came off first
                }
                same.push(si);
            }
            it += 1;
            w.copy_from_slice(&winding[s * m..(s + 1) * m]);
            if v == 1 {
                if !veto.allows(&w) {
                    continue;
                }
                let mut taken = Vec::new();
                let mut i = s;
                while states[i].parent != u32::MAX {
                    let p = states[i].parent as usize;
                    taken.push(&q.edges[states[p].vertex][states[i].edge as usize]);
                    i = p;
                }
                let mut path = vec![req.start];
                path.extend(taken.iter().rev().flat_map(|e| e.points.iter().copied()));
                path.dedup();
                let stats = PlanStats::search(clock.elapsed_s(), it, states.len());
                found.push(PlanOutcome { path, stats, tangle_free: Some(true) });
                if found.len() >= k.max(1) {
                    return Ok(found);
                }
                continue;
            }
            for (k, e) in q.edges[v].iter().enumerate() {
                let ng = g + e.length;
                if ng + h(e.to) > cap {
                    continue;
                }
                let mut nw = w.clone();
                let mut prev = q.points[v];
                let mut allowed = true;
                for &p in &e.points {
                    add_segment_winding(prev, p, &centers, &mut nw);
                    allowed &= self.cfg.veto == VetoMode::End || veto.allows(&nw);
                    prev = p;
                }
                if !allowed {
                    continue;
                }
                if !tethered {
                    let slot = best.entry((e.to, key(&nw))).or_insert(u32::MAX);
                    if *slot != u32::MAX && states[*slot as usize].g <= ng + 1e-12 {
                        continue;
                    }
                    if *slot != u32::MAX {
                        states[*slot as usize].g = f64::INFINITY;
                    }
                    *slot = states.len() as u32;
                } else {
                    tethers.push(None);
                    bounds.push(TetherBounds::UNKNOWN);
                }
                let id = states.len() as u32;
                states.push(State { vertex: e.to, g: ng, parent: si, edge: k as u32 });
                winding.extend_from_slice(&nw);
                open.push(Reverse(((ng + h(e.to)).to_bits(), id)));
            }
        }
        if found.is_empty() {
            return Err(PlanError::SearchExhausted { expanded: it, states: states.len() });
        }
        Ok(found)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::bound_cases;
    use rand::SeedableRng;

    #[test]
    fn the_bounds_that_spare_a_reading_hold_and_the_relaxed_search_first_changes_no_path() {
        // Every vertex the bounds keep within the limits is read all the same (under
        // `cfg(test)`) and must be within its bounds, so the searches are the ones that read
        // every vertex: the search with a tether per state (two classes asked for: it runs
        // whatever the relaxed search finds), and the check of the relaxed search's path. The
        // path found the relaxed way first is the optimum that search gives.
        let (mut plans, mut relaxed) = (0, 0);
        for case in bound_cases::cases(12) {
            let cfg =
                TopoVgConfig { tether_length: Some(case.budget), capstan: Some(case.capstan), ..Default::default() };
            let (req, stop) = (case.request(0.02), StopCondition::time(60.0));
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
            let one = TopoVg::new(cfg.clone()).plan(&req, &stop, &mut rng);
            let exact = TopoVg::new(cfg.clone()).plan_classes(&req, &stop, 2);
            match (one, exact) {
                (Ok(a), Ok(b)) => {
                    // Equal in length (a tie could order two paths either way).
                    let (la, lb) = (polyline_length(&a.path), polyline_length(&b[0].path));
                    assert!((la - lb).abs() <= 1e-9 * lb.max(1.0), "{la} against {lb}");
                    plans += 1;
                }
                (Err(_), Err(_)) => {}
                (a, b) => panic!("the two searches disagree: {:?} and {:?}", a.map(|o| o.path), b.map(|o| o.len())),
            }
            // The relaxed search's path passes its check wherever the winding veto alone keeps
            // the same path.
            let plain = TopoVg::new(TopoVgConfig::default()).plan(&req, &stop, &mut rng);
            relaxed += usize::from(
                plain.is_ok_and(|p| TopoVg::new(cfg).plan(&req, &stop, &mut rng).is_ok_and(|o| o.path == p.path)),
            );
        }
        assert!(plans >= 6, "{plans} of 12 searches found a path");
        assert!(relaxed >= 1, "no search found its path the relaxed way");
        audit::TOPO_VG.assert_exercised(500, 10);
        audit::PATH_CHECK.assert_exercised(20, 1);
    }
}
