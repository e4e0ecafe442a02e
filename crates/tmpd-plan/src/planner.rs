//! The planner interface, OMPL-style: a request, a stop condition, the caller's RNG, and a typed
//! outcome.

use crate::PlanError;
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tmpd_geom::{Scene, Vec2, atan2_approx};
use tmpd_topo::{
    CapstanVeto, ClassKey, FreeSpace, SearchTether, TautReading, TetherState, within_limits, within_tether_length,
};

/// One planning query.
#[derive(Clone, Copy, Debug)]
pub struct PlanRequest<'a> {
    /// The workspace.
    pub scene: &'a Scene,
    /// Collision radius of the robot.
    pub robot_radius: f64,
    /// Where the robot is.
    pub start: Vec2,
    /// Where it must go.
    pub goal: Vec2,
    /// The tether so far (its end must be `start`); `None` for a tether-free query.
    pub tether: Option<&'a TetherState>,
}

impl PlanRequest<'_> {
    /// Checks the robot radius, the start and the goal (bounds and clearance), and that the
    /// tether ends at the start.
    pub fn validate(&self) -> Result<(), PlanError> {
        let r = self.robot_radius;
        if !(r.is_finite() && r >= 0.0) {
            return Err(PlanError::InvalidRadius { radius: r });
        }
        if !(self.start.is_finite() && self.scene.point_is_free(self.start, r)) {
            return Err(PlanError::InvalidStart { point: self.start, radius: r });
        }
        if !(self.goal.is_finite() && self.scene.point_is_free(self.goal, r)) {
            return Err(PlanError::InvalidGoal { point: self.goal, radius: r });
        }
        // The benchmark counts a step as reached within 1e-6 of its goal: the same tolerance.
        if let Some(t) = self.tether.filter(|t| t.end().dist(self.start) > 1e-6) {
            return Err(PlanError::TetherNotAtStart { end: t.end() });
        }
        Ok(())
    }
}

/// Checks that setting `field` is a positive finite number (`allow_inf`: or +∞, e.g. a threshold
/// that vetoes nothing).
pub(crate) fn check_positive(field: &'static str, value: f64, allow_inf: bool) -> Result<(), PlanError> {
    let ok = value > 0.0 && (value.is_finite() || allow_inf);
    let expected = if allow_inf { "a positive number" } else { "a positive finite number" };
    if ok { Ok(()) } else { Err(PlanError::InvalidSetting { field, value, expected }) }
}

/// Checks a tether length budget (`tether_length`, `None`: no budget) against the request's
/// tether: the budget must be positive and the tether not already longer.
pub(crate) fn check_tether_length(field: &'static str, limit: Option<f64>, req: &PlanRequest) -> Result<(), PlanError> {
    let Some(limit) = limit else { return Ok(()) };
    check_positive(field, limit, true)?;
    let length = req.tether.map_or(0.0, |t| t.taut_length());
    if within_tether_length(Some(limit), length) { Ok(()) } else { Err(PlanError::TetherTooLong { length, limit }) }
}

/// Checks an optional capstan veto's settings; `fields` name its `mu` and `max_ratio`.
pub(crate) fn check_capstan(fields: [&'static str; 2], capstan: Option<CapstanVeto>) -> Result<(), PlanError> {
    match capstan.and_then(|c| c.invalid()) {
        Some((name, value, expected)) => {
            let field = if name == "mu" { fields[0] } else { fields[1] };
            Err(PlanError::InvalidSetting { field, value, expected })
        }
        None => Ok(()),
    }
}

/// Whether the robot following `path` from the end of `tether` keeps it sliding under `capstan`
/// at every vertex (always, without a veto).
pub(crate) fn slides_along(
    tether: &TetherState,
    capstan: Option<CapstanVeto>,
    path: &[Vec2],
) -> Result<bool, PlanError> {
    match capstan {
        Some(c) => Ok(tether.max_capstan_ratio_along(path, c.mu)? < c.max_ratio),
        None => Ok(true),
    }
}

/// The first vertex of `path` (its index) where the robot following it from the request's start
/// has a taut tether of history ∪ the prefix longer than `limit` or, under a capstan veto,
/// snagged; `None` where it keeps within both at every vertex (always, with neither). A tether
/// already over the length limit at the start gives 0. Every segment of the path keeps
/// `clearance` or more from every obstacle (0 where not known): the tether is read only where
/// [`TetherBounds`] from the last reading cannot keep it within the limits.
pub(crate) fn first_vertex_over_tether_limits(
    req: &PlanRequest,
    space: &mut SpaceCache,
    limit: Option<f64>,
    capstan: Option<CapstanVeto>,
    path: &[Vec2],
    clearance: f64,
) -> Result<Option<usize>, PlanError> {
    if limit.is_none() && capstan.is_none() {
        return Ok(None);
    }
    let mut tether = space.search_tether(req)?;
    let first = tether.reading();
    if !within_tether_length(limit, first.length) {
        return Ok(Some(0));
    }
    let limits = TetherLimits::new(limit, capstan, tether.space());
    let (mut bound, mut prev) = (TetherBounds::read(first), tether.end());
    let skip = usize::from(path.first() == Some(&tether.end()));
    for (i, &p) in path.iter().enumerate().skip(skip) {
        tether.extend(&[p])?;
        bound = bound.after(prev, p, clearance);
        prev = p;
        if !limits.check(&mut bound, &audit::PATH_CHECK, || Ok(tether.reading()))? {
            return Ok(Some(i));
        }
    }
    Ok(None)
}

/// A search's length budget and capstan veto, and whether bounds may spare readings of its
/// tethers ([`bounds_hold`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct TetherLimits {
    limit: Option<f64>,
    capstan: Option<CapstanVeto>,
    bounded: bool,
    /// A wrap below which the capstan veto surely passes (`ln K / μ` less a margin far above the
    /// rounding of `e^{μθ}`): bounds are checked at most states, and most are far below it, so
    /// they skip the exponential.
    sure_wrap: f64,
}

impl TetherLimits {
    /// The limits of a search whose tethers are drawn on `space`.
    pub fn new(limit: Option<f64>, capstan: Option<CapstanVeto>, space: &FreeSpace) -> Self {
        Self { limit, capstan, bounded: bounds_hold(space), sure_wrap: sure_wrap(capstan) }
    }

    /// Whether bounds `(length, wrap)` keep within the limits.
    fn bounds_within(self, (length, wrap): (f64, f64)) -> bool {
        if wrap < self.sure_wrap {
            within_tether_length(self.limit, length)
        } else {
            within_limits(self.limit, self.capstan, (length, wrap))
        }
    }

    /// Whether a tether read as `r` keeps within the limits.
    pub fn allows(self, r: TautReading) -> bool {
        within_limits(self.limit, self.capstan, (r.length, r.wrap))
    }

    /// Whether a state with bounds `bound` keeps within the limits: by its bounds where they keep
    /// within them, or else by a reading (`read`), whose bounds become its own. Unit tests read
    /// the states the bounds spare anyway, and `audit` checks them against their bounds.
    pub fn check(
        self,
        bound: &mut TetherBounds,
        audit: &audit::Audit,
        read: impl FnMut() -> Result<TautReading, PlanError>,
    ) -> Result<bool, PlanError> {
        self.check_reading(bound, audit, read).map(|(within, _)| within)
    }

    /// [`TetherLimits::check`], and whether the bounds are now a reading's (`read` also runs
    /// under unit tests where they are not).
    pub fn check_reading(
        self,
        bound: &mut TetherBounds,
        audit: &audit::Audit,
        mut read: impl FnMut() -> Result<TautReading, PlanError>,
    ) -> Result<(bool, bool), PlanError> {
        if self.bounded && self.bounds_within(bound.get()) {
            #[cfg(test)]
            audit.spared(read()?, *bound);
            return Ok((true, false));
        }
        let r = read()?;
        #[cfg(test)]
        audit.read(!self.allows(r));
        #[cfg(not(test))]
        let _ = audit;
        *bound = TetherBounds::read(r);
        Ok((self.allows(r), true))
    }
}

/// What unit tests see of each search's bounds ([`TetherLimits::check`]), over the test binary's
/// run.
pub(crate) mod audit {
    use std::sync::atomic::AtomicUsize;
    #[cfg(test)]
    use {super::TetherBounds, std::sync::atomic::Ordering, tmpd_topo::TautReading};

    /// The states a search's bounds spared a reading, and the readings that refused a state.
    #[cfg_attr(not(test), allow(dead_code))]
    pub struct Audit {
        spared: AtomicUsize,
        refused: AtomicUsize,
    }

    pub static TOPO_ASTAR: Audit = Audit::new();
    pub static TOPO_RRT: Audit = Audit::new();
    pub static TOPO_VG: Audit = Audit::new();
    pub static PATH_CHECK: Audit = Audit::new();

    impl Audit {
        const fn new() -> Self {
            Self { spared: AtomicUsize::new(0), refused: AtomicUsize::new(0) }
        }

        /// A reading of a state its bounds kept within the limits: within those bounds.
        #[cfg(test)]
        pub fn spared(&self, r: TautReading, bound: TetherBounds) {
            let bound = bound.get();
            assert!(r.length <= bound.0 && r.wrap <= bound.1, "({}, {}) over the bounds {bound:?}", r.length, r.wrap);
            self.spared.fetch_add(1, Ordering::Relaxed);
        }

        /// Counts a reading that refused a state.
        #[cfg(test)]
        pub fn read(&self, refused: bool) {
            self.refused.fetch_add(usize::from(refused), Ordering::Relaxed);
        }

        /// At least this many spared states and refusals were seen.
        #[cfg(test)]
        pub fn assert_exercised(&self, spared: usize, refused: usize) {
            let (s, r) = (self.spared.load(Ordering::Relaxed), self.refused.load(Ordering::Relaxed));
            assert!(s >= spared && r >= refused, "{s} states spared a reading, {r} refused");
        }
    }
}

/// Upper bounds on the taut length and wrap angle of a search state's tether, from its last
/// reading and the straight moves since: a search that checks the length budget or the capstan
/// veto at every state reads a state's tether only where the bounds cannot keep it within the
/// limits.
///
/// A move of length δ lengthens the taut tether by at most δ (the taut tether before, then the
/// move, is a path of its class). The wrap angle changes only as the last free piece turns while
/// it hangs from a contact (which lies on an obstacle within [`CONTACT_OUTSIDE`]; contacts come
/// and go at a bend of zero; hanging from the anchor, the tether has no contact and no wrap), by R
/// in all since the reading, and two bounds hold on R:
/// - a move whose every point is c or more from every obstacle turns a piece hanging from a
///   contact by at most δ / c;
/// - along a straight move the last piece (from a contact or the anchor) turns monotonically
///   towards the move's direction and never past it (its pivots all lie on one side of the line),
///   so its angle φ to the move's direction shrinks by what it turns, and grows at a corner of the
///   path by no more than the corner's angle: all it turns, R included, plus |φ| is at most T,
///   |φ| at the reading plus the path's angles since.
///
/// So after each move R ≤ min(R's bound before + δ / c, T), the bound kept. Both need c > 0: the
/// slack below holds for a last piece at least that long.
///
/// The reading itself gets a slack for the drawing: the drawing moves a bend by up to its
/// outlines' depth (8.5 × 10⁻⁵ m at the default settings) where the funnel gains or drops a vertex
/// or a chord is split, which moves the wrap by far less than 0.1 rad and the length by far less
/// than 10⁻⁴ m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct TetherBounds {
    length: f64,
    /// The reading's wrap (with its slack) plus R's bound.
    wrap: f64,
    /// The reading's wrap (with its slack) plus T.
    turn: f64,
    /// The direction the next move's angle is taken from: the last move's, or at a reading the
    /// last piece's (zero where unknown: φ may then be anything up to π).
    dir: Vec2,
}

impl TetherBounds {
    /// No bounds: a state not read yet.
    pub const UNKNOWN: Self =
        Self { length: f64::INFINITY, wrap: f64::INFINITY, turn: f64::INFINITY, dir: Vec2 { x: 0.0, y: 0.0 } };

    /// A reading's bounds.
    pub fn read(r: TautReading) -> Self {
        let (length, wrap) = (r.length + 1e-4, r.wrap + 0.1);
        Self { length, wrap, turn: wrap, dir: r.last_piece }
    }

    /// The bounds after a straight move of length `step` of a tether whose contacts were
    /// followed through it from a reading ([`tmpd_topo::ContactStacks`]): the followed wrap
    /// `wrap`, with the reading's slack (the followed wrap, on the true shapes, is within 10⁻³ of
    /// the drawn one), and the last piece `piece`.
    pub fn with_followed(self, step: f64, wrap: f64, piece: Vec2) -> Self {
        let wrap = wrap + 0.1;
        Self { length: self.length + step, wrap, turn: wrap, dir: piece }
    }

    /// The bounds after a straight move from `from` to `to` whose every point is `clearance` or
    /// more from every obstacle.
    pub fn after(self, from: Vec2, to: Vec2, clearance: f64) -> Self {
        let (step, d) = (from.dist(to), to - from);
        if step == 0.0 {
            return self;
        }
        let c = clearance - CONTACT_OUTSIDE;
        if c <= 0.0 {
            return Self { length: self.length + step, ..Self::UNKNOWN };
        }
        let phi = angle_above(self.dir, d);
        let turn = self.turn + phi;
        Self { length: self.length + step, wrap: (self.wrap + step / c).min(turn), turn, dir: d }
    }

    /// The bounds on the taut length and the wrap angle.
    pub fn get(self) -> (f64, f64) {
        (self.length, self.wrap)
    }
}

/// [`TetherLimits::sure_wrap`] of a capstan veto (∞ without one).
fn sure_wrap(capstan: Option<CapstanVeto>) -> f64 {
    capstan.map_or(f64::INFINITY, |c| {
        // K = ∞ is valid, and exp overflows to ∞ past μθ ≈ 709.8: no wrap is sure beyond that.
        let ln_k = c.max_ratio.min(f64::MAX).ln();
        if ln_k > 1e-6 { ln_k / c.mu * (1.0 - 1e-6) } else { f64::NEG_INFINITY }
    })
}

/// An upper bound on the angle between `u` and `v` (radians, in `[0, π]`; π where either is zero,
/// a direction unknown), above it by at most 5 × 10⁻⁵: a bound needs no more, and a polynomial
/// arctangent ([`atan2_approx`]) costs a fraction of `atan2`, which every node of a checked branch
/// takes.
fn angle_above(u: Vec2, v: Vec2) -> f64 {
    let (y, x) = (u.cross(v).abs(), u.dot(v));
    if y == 0.0 && x == 0.0 {
        return std::f64::consts::PI;
    }
    (atan2_approx(y, x) + 2e-5).min(std::f64::consts::PI)
}

/// Whether [`TetherBounds::read`]'s slack holds for tethers drawn on `tether`'s free space: one drawn
/// more coarsely than the default is read at every state instead.
pub(crate) fn bounds_hold(space: &FreeSpace) -> bool {
    space.sagitta() <= tmpd_topo::FreeSpaceConfig::default().sagitta
}

/// How far outside its obstacle a tether's contact may lie (the triangulation's outlines are
/// within 10⁻⁴ m of the obstacles).
const CONTACT_OUTSIDE: f64 = 1e-3;

/// Test cases for [`TetherBounds`]' searches: random scenes, a history that wanders among their
/// obstacles, and a length budget and capstan veto that bind.
#[cfg(test)]
pub(crate) mod bound_cases {
    use super::*;
    use crate::PlanRequest;
    use tmpd_geom::{Bounds, Obstacle};

    /// One query: the scene, the tether's history, the goal and the limits.
    pub struct Case {
        pub scene: Scene,
        pub tether: TetherState,
        pub goal: Vec2,
        pub budget: f64,
        pub capstan: CapstanVeto,
    }

    impl Case {
        pub fn request(&self, robot_radius: f64) -> PlanRequest<'_> {
            let start = self.tether.end();
            PlanRequest { scene: &self.scene, robot_radius, start, goal: self.goal, tether: Some(&self.tether) }
        }
    }

    /// `n` cases: ten circles and boxes each, a history of five moves, a budget 2 m over the
    /// tether's length and a veto at 1 rad over its wrap angle (μ = 0.3).
    pub fn cases(n: usize) -> Vec<Case> {
        let mut k = 7u64;
        let mut uniform = move || {
            k = k.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (k >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| {
                let obstacles: Vec<Obstacle> = (0..10)
                    .map(|i| {
                        let c = Vec2::new(1.6 * uniform() - 0.8, 1.6 * uniform() - 0.8);
                        let h = 0.04 + 0.08 * uniform();
                        if i % 3 == 2 { Obstacle::rect(c, Vec2::new(h, 0.7 * h)) } else { Obstacle::circle(c, h) }
                    })
                    .collect();
                let scene = Scene::new(Bounds::square(1.0), obstacles);
                let mut points: Vec<Vec2> = Vec::new();
                while points.len() < 7 {
                    let p = Vec2::new(1.8 * uniform() - 0.9, 1.8 * uniform() - 0.9);
                    if scene.point_is_free(p, 0.06) && points.last().is_none_or(|&q| scene.segment_is_free(q, p, 0.02))
                    {
                        points.push(p);
                    }
                }
                let space = Arc::new(FreeSpace::new(&scene).expect("a valid scene"));
                let tether = TetherState::from_path(space, &points[..6]).expect("a free history");
                let (length, wrap) = tether.length_and_wrap();
                let capstan = CapstanVeto { mu: 0.3, max_ratio: (0.3 * (wrap + 1.0)).exp() };
                Case { scene, tether, goal: points[6], budget: length + 2.0, capstan }
            })
            .collect()
    }
}

/// The triangulated free space of the last scene a planner saw, rebuilt when the scene changes.
#[derive(Debug, Default)]
pub(crate) struct SpaceCache(Option<(Scene, Arc<FreeSpace>)>);

impl SpaceCache {
    /// The free space of `scene`.
    pub fn get(&mut self, scene: &Scene) -> Result<Arc<FreeSpace>, PlanError> {
        if let Some((s, space)) = &self.0
            && s == scene
        {
            return Ok(space.clone());
        }
        let space = Arc::new(FreeSpace::new(scene)?);
        self.0 = Some((scene.clone(), space.clone()));
        Ok(space)
    }

    /// The request's tether as a search copy (the sleeve without the history:
    /// [`TetherState::for_search`]), or, without one, a tether anchored at the start.
    pub fn search_tether(&mut self, req: &PlanRequest) -> Result<SearchTether, PlanError> {
        Ok(match req.tether {
            Some(t) => t.for_search(),
            None => TetherState::new(self.get(req.scene)?, req.start)?.for_search(),
        })
    }
}

/// Checks a [`ClassKey`]'s tolerance.
pub(crate) fn check_class_key(field: &'static str, key: &ClassKey) -> Result<(), PlanError> {
    match *key {
        ClassKey::Exact => Ok(()),
        ClassKey::Winding { tolerance } => check_positive(field, tolerance, false),
    }
}

/// When a planner must stop: after a wall-clock time and/or a number of iterations.
#[derive(Clone, Copy, Debug, Default)]
pub struct StopCondition {
    /// Wall-clock limit.
    pub max_time: Option<Duration>,
    /// Iteration limit (the planner's own unit: samples, expansions, ...).
    pub max_iterations: Option<usize>,
}

impl StopCondition {
    /// Stop after `seconds` (a negative or NaN time is over at once, one too large to hold never).
    pub fn time(seconds: f64) -> Self {
        let t = Duration::try_from_secs_f64(seconds.max(0.0)).unwrap_or(if seconds > 0.0 {
            Duration::MAX
        } else {
            Duration::ZERO
        });
        Self { max_time: Some(t), max_iterations: None }
    }
    /// Stop after `n` iterations.
    pub fn iterations(n: usize) -> Self {
        Self { max_time: None, max_iterations: Some(n) }
    }
    /// Starts the clock.
    pub fn start(&self) -> StopClock {
        StopClock { cond: *self, started: Instant::now() }
    }
}

/// A started [`StopCondition`].
#[derive(Clone, Copy, Debug)]
pub struct StopClock {
    cond: StopCondition,
    started: Instant,
}

impl StopClock {
    /// Whether the search must stop at iteration `it` (time is read every 64 iterations: for
    /// loops whose iterations take microseconds).
    pub fn should_stop(&self, it: usize) -> bool {
        self.cond.max_iterations.is_some_and(|n| it >= n) || (it.is_multiple_of(64) && self.time_is_up())
    }
    /// Whether the search must stop after `it` iterations, reading the time every call (for
    /// iterations that take milliseconds or more, such as a diffusion batch).
    pub fn should_stop_now(&self, it: usize) -> bool {
        self.cond.max_iterations.is_some_and(|n| it >= n) || self.time_is_up()
    }
    fn time_is_up(&self) -> bool {
        self.cond.max_time.is_some_and(|t| self.started.elapsed() >= t)
    }
    /// Seconds since the start.
    pub fn elapsed_s(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }
}

/// What one planning call did. Each planner fills the fields that name its own work and leaves
/// the others `None` (absent from the JSON).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanStats {
    /// Wall-clock time of the call.
    pub time_s: f64,
    /// Search planners: iterations of the main loop (RRT samples, A* expansions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iterations: Option<usize>,
    /// Search planners: nodes in the search structure (tree nodes, A* states).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nodes: Option<usize>,
    /// Topo-RRT: new trees grown after a failed one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restarts: Option<usize>,
    /// Diffusion planners: batches of samples drawn (the first plus the retries).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub batches: Option<usize>,
    /// Diffusion planners: batches after the first (on the hotter retry schedule).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub retries: Option<usize>,
    /// TMPD: batches with samples that first retrace the executed history (retries, and a first
    /// batch with `SamplerConfig::first_unwind` samples).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub retraced: Option<usize>,
    /// Diffusion planners: network evaluations over all batches (each batch's steps of the
    /// reverse process and its final refinements that run the network).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub evaluations: Option<usize>,
    /// Diffusion planners: samples drawn over all batches.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<usize>,
    /// Diffusion planners: collision-free samples (TMPD's candidates).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub free_samples: Option<usize>,
    /// TMPD: homotopy classes among the candidates.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub classes: Option<usize>,
    /// TMPD: classes whose taut tether the back-end computed before one passed the veto.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub classes_evaluated: Option<usize>,
    /// TMPD with `candidates: diffusion+topo-vg`: Topo-VG's classes added to the pool.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub topo_vg_candidates: Option<usize>,
    /// TMPD with `candidates: diffusion+topo-vg`: whether the back-end chose one of them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chose_topo_vg: Option<bool>,
}

impl PlanStats {
    /// The stats of a search planner.
    pub fn search(time_s: f64, iterations: usize, nodes: usize) -> Self {
        Self { time_s, iterations: Some(iterations), nodes: Some(nodes), ..Self::default() }
    }
}

/// A found path with its statistics.
#[derive(Clone, Debug)]
pub struct PlanOutcome {
    /// From the start to the goal, collision-free.
    pub path: Vec<Vec2>,
    /// Counters.
    pub stats: PlanStats,
    /// The planner's own verdict on whether the taut tether of the request's tether ∪ `path` is
    /// tangle-free; `None` from a tether-blind planner, which makes no claim.
    pub tangle_free: Option<bool>,
}

/// A motion planner. It takes its randomness from the caller (never a global RNG), so the same
/// seed gives the same result.
pub trait Planner {
    /// Short name (as on the command line).
    fn name(&self) -> &'static str;
    /// Plans from `req.start` to `req.goal`.
    fn plan(&mut self, req: &PlanRequest, stop: &StopCondition, rng: &mut dyn Rng) -> Result<PlanOutcome, PlanError>;
    /// The settings it plans with, as recorded by the benchmarks (`config.json`).
    fn settings(&self) -> serde_json::Value {
        serde_json::Value::Null
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wrap_sure_to_pass_passes_the_exponential_too() {
        for mu in [0.0, 1e-300, 0.3, 1.0, 1000.0] {
            for max_ratio in [1.0 + 1e-9, 1.5, 5.0, 1e300, f64::MAX, f64::INFINITY] {
                let capstan = Some(CapstanVeto { mu, max_ratio });
                let limits = TetherLimits { limit: None, capstan, bounded: true, sure_wrap: sure_wrap(capstan) };
                for wrap in [0.0, 1e-3, 0.5, 5.36, 5.3648, 100.0, 709.0, 1e4, f64::INFINITY] {
                    let exact = within_limits(None, capstan, (0.0, wrap));
                    assert_eq!(limits.bounds_within((0.0, wrap)), exact, "μ {mu}, K {max_ratio}, θ {wrap}");
                }
            }
        }
    }

    #[test]
    fn angle_above_bounds_the_angle_closely() {
        // Every direction against every other on a fine grid, the axes and opposite ones among
        // them, at scales far apart.
        let n = 720;
        for i in 0..n {
            for j in (0..n).step_by(7) {
                let (a, b) =
                    (std::f64::consts::TAU * i as f64 / n as f64, 0.37 + std::f64::consts::TAU * j as f64 / n as f64);
                let (u, v) = (Vec2::new(a.cos(), a.sin()) * 1e-3, Vec2::new(b.cos(), b.sin()) * 7.0);
                for (u, v) in [(u, v), (u, u * 2.0), (u, u * -3.0)] {
                    let exact = u.cross(v).atan2(u.dot(v)).abs();
                    let above = angle_above(u, v);
                    assert!(above >= exact && above <= exact + 5e-5, "{above} for {exact}");
                }
            }
        }
    }
}
