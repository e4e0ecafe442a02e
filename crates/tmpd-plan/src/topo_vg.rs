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

use crate::planner::{SpaceCache, check_capstan, check_tether_length};
use crate::tangent_graph::{QueryGraph, TangentGraph};
use crate::{PlanError, PlanOutcome, PlanRequest, PlanStats, Planner, StopCondition};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};
use std::sync::Arc;
use tmpd_geom::{Vec2, polyline_length};
use tmpd_topo::{CapstanVeto, DEFAULT_THRESHOLD, TetherState, Veto, VetoMode, add_segment_winding, within_limits};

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
    /// (classes the winding vector cannot tell apart count as one). Fewer than `k` when the search
    /// runs out; an error only when it finds none.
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
        let veto = Veto::new(self.cfg.threshold);
        let centers: Vec<Vec2> = req.scene.obstacles.iter().map(|o| o.shape.center()).collect();
        let m = centers.len();
        let base = req.tether.map_or_else(|| vec![0.0; m], |t| t.winding().to_vec());
        // Under a length budget or a capstan veto each state carries its tether (a search copy:
        // the sleeve alone).
        let mut tethers: Vec<TetherState> = Vec::new();
        if limit.is_some() || capstan.is_some() {
            tethers.push(self.space.search_tether(req)?);
        }
        let key = |w: &[f64], t: Option<&TetherState>| -> Box<[i64]> {
            match t {
                Some(t) => t.homotopy_key().0.iter().map(|&x| x as i64).collect(),
                None => w.iter().map(|x| (x * KEY_SCALE).round() as i64).collect(),
            }
        };
        let h = |v: usize| q.points[v].dist(req.goal);
        let mut states = vec![State { vertex: 0, g: 0.0, parent: u32::MAX, edge: 0 }];
        let mut winding: Vec<f64> = base.clone();
        let mut best: HashMap<(usize, Box<[i64]>), u32> = HashMap::from([((0, key(&base, tethers.first())), 0)]);
        let mut open = BinaryHeap::from([Reverse((h(0).to_bits(), 0u32))]);
        let mut w = vec![0.0; m];
        let mut it = 0;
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
                let tether = match tethers.get(s) {
                    Some(t) => {
                        let mut t = t.search_copy();
                        for &p in &e.points {
                            t.extend(&[p])?;
                            if !within_limits(limit, capstan, t.length_and_wrap()) {
                                allowed = false;
                                break;
                            }
                        }
                        Some(t)
                    }
                    None => None,
                };
                if !allowed {
                    continue;
                }
                let slot = best.entry((e.to, key(&nw, tether.as_ref()))).or_insert(u32::MAX);
                if *slot != u32::MAX && states[*slot as usize].g <= ng + 1e-12 {
                    continue;
                }
                if *slot != u32::MAX {
                    states[*slot as usize].g = f64::INFINITY;
                }
                let id = states.len() as u32;
                *slot = id;
                states.push(State { vertex: e.to, g: ng, parent: si, edge: k as u32 });
                winding.extend_from_slice(&nw);
                tethers.extend(tether);
                open.push(Reverse(((ng + h(e.to)).to_bits(), id)));
            }
        }
        if found.is_empty() {
            return Err(PlanError::SearchExhausted { expanded: it, states: states.len() });
        }
        Ok(found)
    }
}
