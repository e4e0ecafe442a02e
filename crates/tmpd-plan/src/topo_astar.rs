//! Topo-A* (paper Sec. V-A; after Kim, Bhattacharya & Kumar 2014): 8-connected grid search over
//! states (lattice point, homotopy key), rejecting states whose tether would wind `≥ W_th`.
//!
//! The key is the exact reduced sleeve ([`SleeveArena`], default) or, as in the paper, the winding
//! vector rounded to multiples of the [`ClassKey::Winding`] tolerance. A state's winding vector needs no per-move `atan2`: it is
//! `W_hist + turns(p) − turns(start) + Σ cut crossings`, and the crossings are integer counts
//! updated by sign tests.

use crate::planner::{
    SpaceCache, TetherBounds, TetherLimits, audit, check_capstan, check_tether_length, first_vertex_over_tether_limits,
};
use crate::{PlanError, PlanOutcome, PlanRequest, PlanStats, Planner, StopCondition};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};
use tmpd_geom::Vec2;
use tmpd_topo::{
    CapstanVeto, ClassKey, DEFAULT_THRESHOLD, SearchTether, SleeveArena, TautReading, Veto, VetoMode, angle_turns,
    cut_crossing, winding_cell,
};

/// Topo-A* parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TopoAstarConfig {
    /// Lattice spacing (the paper: 0.01; its code: 0.005).
    pub resolution: f64,
    /// Homotopy key of the closed set: the exact reduced sleeve, or the winding vector rounded to
    /// multiples of the tolerance (the paper's code: 0.1).
    pub key: ClassKey,
    /// Tangle threshold `W_th`.
    pub threshold: f64,
    /// When the veto is checked. Every state is checked as it is generated, which is
    /// [`VetoMode::Along`] exactly (vertex checks are exact: [`tmpd_topo::max_abs_winding_along`]);
    /// `end` prunes the same way (today's planner, stricter than the paper's end check), so both
    /// give the same paths.
    pub veto: VetoMode,
    /// Tether length budget (`None`: none): the taut tether of history ∪ every prefix of the path
    /// stays within it. With the exact key, a pruning: every state's tether is checked as it is
    /// expanded. With the winding key, a veto on the path found at the goal: the search goes on
    /// to the next goal state when it fails, so it may miss a path that keeps within it.
    pub tether_length: Option<f64>,
    /// The capstan (snag) veto (`None`: none, the paper's): the taut tether slides
    /// (`e^{μθ} < max_ratio`) at every vertex of the path. Checked like the length budget.
    pub capstan: Option<CapstanVeto>,
}

impl Default for TopoAstarConfig {
    fn default() -> Self {
        Self {
            resolution: 0.01,
            key: ClassKey::Exact,
            threshold: DEFAULT_THRESHOLD,
            veto: VetoMode::End,
            tether_length: None,
            capstan: None,
        }
    }
}

/// The Topo-A* planner. It triangulates a scene once and reuses it while the scene is unchanged.
#[derive(Debug, Default)]
pub struct TopoAstar {
    /// Parameters.
    pub cfg: TopoAstarConfig,
    space: SpaceCache,
}

impl TopoAstar {
    /// A planner with these parameters.
    pub fn new(cfg: TopoAstarConfig) -> Self {
        Self { cfg, space: SpaceCache::default() }
    }
}

const MOVES: [(i32, i32); 8] = [(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1)];

/// A lattice point and a homotopy key (a sleeve id, or a quantised winding vector).
type StateKey = ((i32, i32), Box<[i32]>);

struct State {
    cell: (i32, i32),
    parent: u32,
    g: f64,
    sleeve: u32,
    /// The tether snags or runs over its length here (found from a goal path through it), so
    /// every path on from it does too: it and what follows it are not expanded.
    dead: bool,
    /// Upper bounds on the taut length and wrap angle of its tether ([`SleeveTethers`]).
    bound: TetherBounds,
}

/// The states from the root to `si`.
fn chain(states: &[State], si: u32) -> Vec<u32> {
    let mut ids = Vec::new();
    let mut i = si;
    while i != u32::MAX {
        ids.push(i);
        i = states[i as usize].parent;
    }
    ids.reverse();
    ids
}

/// The length budget and the capstan veto over a branching search's tethers, one per sleeve
/// ([`SleeveArena`](tmpd_topo::SleeveArena) id): states of one exact class from one root have
/// the same taut tether but for its last piece, to the state's point in the sleeve's last
/// triangle, so a state costs a reading of its sleeve's tether, and a sleeve one copy of its
/// parent sleeve's, made when first read.
///
/// Most states need no reading: a state's bounds ([`TetherBounds`]) are its parent's after the
/// move; where they keep within the limits the state is within them, and it is read only where
/// they do not (its bounds then the reading's).
struct SleeveTethers {
    tethers: Vec<Option<SearchTether>>,
    /// How each sleeve without a tether yet was entered: a straight move from a point of its
    /// parent sleeve (its tether's end anywhere in that sleeve's last triangle) to a point of it.
    entry: Vec<Option<(u32, Vec2, Vec2)>>,
    limits: TetherLimits,
}

impl SleeveTethers {
    /// The request's tether as that of the root sleeve, `None` without a budget or a capstan veto
    /// (nothing to check).
    fn new(
        req: &PlanRequest,
        space: &mut SpaceCache,
        root: u32,
        limit: Option<f64>,
        capstan: Option<CapstanVeto>,
    ) -> Result<Option<Self>, PlanError> {
        if limit.is_none() && capstan.is_none() {
            return Ok(None);
        }
        let root_tether = space.search_tether(req)?;
        let limits = TetherLimits::new(limit, capstan, root_tether.space());
        let mut tethers = vec![None; root as usize + 1];
        tethers[root as usize] = Some(root_tether);
        Ok(Some(Self { tethers, entry: Vec::new(), limits }))
    }

    /// Notes a straight move from `from` in sleeve `parent` to `to` in sleeve `sleeve`: the first
    /// one into a sleeve is how its tether will be made.
    fn enter(&mut self, sleeve: u32, parent: u32, from: Vec2, to: Vec2) {
        let s = sleeve as usize;
        if sleeve == parent || self.tethers.get(s).is_some_and(Option::is_some) {
            return;
        }
        if self.entry.len() <= s {
            self.entry.resize(s + 1, None);
        }
        self.entry[s].get_or_insert((parent, from, to));
    }

    /// A reading of the tether of a state at `x` in sleeve `sleeve`, making the tethers of the
    /// sleeves it was entered through that have none yet.
    fn read(&mut self, sleeve: u32, x: Vec2) -> Result<TautReading, PlanError> {
        let mut missing = Vec::new();
        let mut s = sleeve;
        while self.tethers.get(s as usize).is_none_or(Option::is_none) {
            let entered = self.entry.get(s as usize).copied().flatten();
            let (parent, from, to) = entered.expect("every sleeve a state reached was entered");
            missing.push((s, parent, from, to));
            s = parent;
        }
        for (s, parent, from, to) in missing.into_iter().rev() {
            let mut t = self.tethers[parent as usize].as_ref().expect("made in order").copy();
            t.extend(&[from, to])?;
            if self.tethers.len() <= s as usize {
                self.tethers.resize(s as usize + 1, None);
            }
            self.tethers[s as usize] = Some(t);
        }
        let t = self.tethers[sleeve as usize].as_ref().expect("just made");
        Ok(match t.reading_at(x) {
            Some(r) => r,
            // `x` is in the sleeve's last triangle by construction; were it not, the moved copy.
            None => {
                let mut c = t.copy();
                c.extend(&[x])?;
                c.reading()
            }
        })
    }

    /// Whether a state at `x` in sleeve `sleeve` with bounds `bound` keeps within the limits
    /// ([`TetherLimits::check`]).
    fn check(&mut self, sleeve: u32, x: Vec2, bound: &mut TetherBounds) -> Result<bool, PlanError> {
        let limits = self.limits;
        limits.check(bound, &audit::TOPO_ASTAR, || self.read(sleeve, x))
    }
}

impl Planner for TopoAstar {
    fn name(&self) -> &'static str {
        "topo-astar"
    }

    fn settings(&self) -> serde_json::Value {
        serde_json::to_value(&self.cfg).unwrap_or_default()
    }

    fn plan(&mut self, req: &PlanRequest, stop: &StopCondition, _rng: &mut dyn Rng) -> Result<PlanOutcome, PlanError> {
        req.validate()?;
        crate::planner::check_positive("resolution", self.cfg.resolution, false)?;
        crate::planner::check_positive("threshold", self.cfg.threshold, true)?;
        crate::planner::check_class_key("key.tolerance", &self.cfg.key)?;
        check_tether_length("tether_length", self.cfg.tether_length, req)?;
        check_capstan(["capstan.mu", "capstan.max_ratio"], self.cfg.capstan)?;
        let clock = stop.start();
        let (scene, r) = (req.scene, req.robot_radius);
        let (res, veto) = (self.cfg.resolution, Veto::new(self.cfg.threshold));
        let centers: Vec<Vec2> = scene.obstacles.iter().map(|o| o.shape.center()).collect();
        let m = centers.len();
        let base = req.tether.map_or_else(|| vec![0.0; m], |t| t.winding().to_vec());
        let start_turns: Vec<f64> = centers.iter().map(|&o| angle_turns(req.start, o)).collect();
        let pos = |c: (i32, i32)| req.start + Vec2::new(c.0 as f64 * res, c.1 as f64 * res);
        let winding_at = |p: Vec2, crossings: &[i32], out: &mut [f64]| {
            for k in 0..m {
                out[k] = base[k] + angle_turns(p, centers[k]) - start_turns[k] + crossings[k] as f64;
            }
        };
        let mut arena = match self.cfg.key {
            ClassKey::Exact => Some(SleeveArena::new(self.space.get(scene)?)),
            ClassKey::Winding { .. } => None,
        };
        let root_sleeve = match &mut arena {
            Some(a) => a.root(req.start)?,
            None => 0,
        };
        let unbounded = TetherBounds::UNKNOWN;
        let mut states =
            vec![State { cell: (0, 0), parent: u32::MAX, g: 0.0, sleeve: root_sleeve, dead: false, bound: unbounded }];
        // Under a length budget or a capstan veto with the exact key, one tether per sleeve (its
        // robot anywhere in the sleeve's last triangle) gives every state's tether: a state is
        // checked as it is expanded, and one that snags is never expanded.
        let (limit, capstan) = (self.cfg.tether_length, self.cfg.capstan);
        let mut tethers = match arena {
            Some(_) => SleeveTethers::new(req, &mut self.space, root_sleeve, limit, capstan)?,
            None => None,
        };
        // With the exact key a state's tether is a function of its key (its point and class), so a
        // state that snags bans its key; with the rounded winding key only the state itself.
        let mut banned: std::collections::HashSet<StateKey> = std::collections::HashSet::new();
        let mut crossings: Vec<i32> = vec![0; m];
        let mut best: HashMap<StateKey, u32> = HashMap::new();
        let mut open = BinaryHeap::new();
        let h = |p: Vec2| p.dist(req.goal);
        open.push(Reverse((h(req.start).to_bits(), 0u32)));
        let mut w = vec![0.0; m];
        // Per lattice edge, its `segment_clearance` at the robot radius.
        let mut edge_clearance: HashMap<((i32, i32), usize), f64> = HashMap::new();
        let mut it = 0;
        while let Some(Reverse((_, si))) = open.pop() {
            if clock.should_stop(it) {
                return Err(PlanError::Timeout { best: None, iterations: it, time_s: clock.elapsed_s() });
            }
            let (cell, g, sleeve) = (states[si as usize].cell, states[si as usize].g, states[si as usize].sleeve);
            if g.is_infinite() {
                continue; // superseded by a cheaper state of the same (cell, key)
            }
            let parent = states[si as usize].parent;
            if parent != u32::MAX && states[parent as usize].dead {
                states[si as usize].dead = true;
            }
            if states[si as usize].dead {
                continue;
            }
            let p = pos(cell);
            if let Some(t) = &mut tethers
                && !t.check(sleeve, p, &mut states[si as usize].bound)?
            {
                states[si as usize].dead = true;
                banned.insert((cell, Box::new([sleeve as i32])));
                continue;
            }
            it += 1;
            let cr: Vec<i32> = crossings[si as usize * m..(si as usize + 1) * m].to_vec();
            if p.dist(req.goal) <= res * std::f64::consts::SQRT_2 && scene.segment_is_free(p, req.goal, r) {
                let mut cg = cr.clone();
                for k in 0..m {
                    cg[k] += cut_crossing(p, req.goal, centers[k]) as i32;
                }
                winding_at(req.goal, &cg, &mut w);
                let ids = if veto.allows(&w) { chain(&states, si) } else { Vec::new() };
                // A dead ancestor expanded before it was found dead: a path through it snags.
                if !ids.is_empty() && !ids.iter().any(|&k| states[k as usize].dead) {
                    let mut path: Vec<Vec2> = ids.iter().map(|&k| pos(states[k as usize].cell)).collect();
                    path.push(req.goal);
                    path.dedup();
                    // Over the length budget or snagged at some vertex: that state dies (the goal
                    // itself is no state: this one is expanded like any other). With a tether per
                    // sleeve every state of the path passed as it was expanded: only the move to
                    // the goal is left to check.
                    let over = match (&mut tethers, &mut arena) {
                        (Some(t), Some(a)) => {
                            let goal_sleeve = a.step(sleeve, p, req.goal)?;
                            t.enter(goal_sleeve, sleeve, p, req.goal);
                            let clearance = scene.segment_sdf(p, req.goal, r).0 + r;
                            let mut bound = states[si as usize].bound.after(p, req.goal, clearance);
                            (!t.check(goal_sleeve, req.goal, &mut bound)?).then_some(ids.len())
                        }
                        _ => first_vertex_over_tether_limits(req, &mut self.space, limit, capstan, &path, r)?,
                    };
                    match over {
                        None => {
                            let stats = PlanStats::search(clock.elapsed_s(), it, states.len());
                            return Ok(PlanOutcome { path, stats, tangle_free: Some(true) });
                        }
                        Some(v) => {
                            if let Some(&k) = ids.get(v) {
                                let state = &mut states[k as usize];
                                state.dead = true;
                                if arena.is_some() {
                                    banned.insert((state.cell, Box::new([state.sleeve as i32])));
                                }
                            }
                        }
                    }
                    if states[si as usize].dead {
                        continue;
                    }
                }
            }
            for (d, &(dx, dy)) in MOVES.iter().enumerate() {
                let nc = (cell.0 + dx, cell.1 + dy);
                let q = pos(nc);
                let clearance = *edge_clearance.entry((cell, d)).or_insert_with(|| scene.segment_clearance(p, q, r));
                let free = clearance >= 0.0;
                if !free {
                    continue;
                }
                let mut nc_cr = cr.clone();
                for k in 0..m {
                    nc_cr[k] += cut_crossing(p, q, centers[k]) as i32;
                }
                winding_at(q, &nc_cr, &mut w);
                if !veto.allows(&w) {
                    continue;
                }
                let (nsleeve, key): (u32, Box<[i32]>) = match (&mut arena, self.cfg.key) {
                    (Some(a), _) => {
                        let s = a.step(sleeve, p, q)?;
                        (s, Box::new([s as i32]))
                    }
                    (None, ClassKey::Winding { tolerance }) => (0, winding_cell(&w, tolerance)),
                    (None, ClassKey::Exact) => (0, Box::new([])),
                };
                if banned.contains(&(nc, key.clone())) {
                    continue;
                }
                let ng = g + p.dist(q);
                let entry = best.entry((nc, key)).or_insert(u32::MAX);
                if *entry != u32::MAX && states[*entry as usize].g <= ng + 1e-12 {
                    continue;
                }
                if let Some(t) = &mut tethers {
                    t.enter(nsleeve, sleeve, p, q);
                }
                let bound = states[si as usize].bound.after(p, q, clearance + r);
                let id = states.len() as u32;
                states.push(State { cell: nc, parent: si, g: ng, sleeve: nsleeve, dead: false, bound });
                crossings.extend_from_slice(&nc_cr);
                if *entry != u32::MAX {
                    // Superseded: mark the old state stale.
                    states[*entry as usize].g = f64::INFINITY;
                }
                *entry = id;
                open.push(Reverse(((ng + h(q)).to_bits(), id)));
            }
        }
        Err(PlanError::SearchExhausted { expanded: it, states: states.len() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::bound_cases;
    use rand::SeedableRng;
    use tmpd_topo::TetherState;

    #[test]
    fn the_bounds_that_spare_a_reading_hold() {
        // Every state the bounds keep within the limits is read all the same
        // ([`SleeveTethers::check`] under `cfg(test)`) and must be within its bounds, so the
        // search is the one that reads every state.
        let mut plans = 0;
        for case in bound_cases::cases(12) {
            let cfg = TopoAstarConfig {
                resolution: 0.02,
                tether_length: Some(case.budget),
                capstan: Some(case.capstan),
                ..Default::default()
            };
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
            plans += usize::from(
                TopoAstar::new(cfg).plan(&case.request(0.02), &StopCondition::time(60.0), &mut rng).is_ok(),
            );
        }
        assert!(plans >= 6, "{plans} of 12 searches found a path");
        audit::TOPO_ASTAR.assert_exercised(1000, 10);
    }

    #[test]
    fn a_coarser_drawing_than_the_slack_allows_spares_no_reading() {
        let case = &bound_cases::cases(1)[0];
        assert!(crate::planner::bounds_hold(case.tether.space()));
        let coarse = tmpd_topo::FreeSpaceConfig { sagitta: 1e-3, depth: 2.5e-3, ..Default::default() };
        let space = std::sync::Arc::new(tmpd_topo::FreeSpace::with_config(&case.scene, &coarse).unwrap());
        assert!(!crate::planner::bounds_hold(TetherState::new(space, case.tether.end()).unwrap().space()));
    }
}
