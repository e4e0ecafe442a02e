//! [`TetherState`]: the anchor, the executed history, its exact homotopy class and taut tether,
//! updated incrementally as segments are appended.

use crate::freespace::{Drawn, FreeSpace, HomotopyKey, bend_angle, reduce_push};
use crate::funnel::{Funnel, Side, with_room};
use crate::winding::cut_turns;
use crate::{Contact, TopoError, angle_turns};
use std::sync::{Arc, OnceLock};
use tmpd_geom::{Vec2, polyline_length};

/// One level of the sleeve above the first triangle: the portal crossed to reach it.
#[derive(Clone, Copy, Debug)]
struct Level {
    left: u32,
    right: u32,
    /// Funnel undo mark taken before this portal was added.
    mark: usize,
}

/// The tether of a robot: anchor, executed history, and the state from which its taut
/// configuration and exact homotopy class follow.
///
/// Appending a polyline walks only the triangles that polyline crosses: levels are pushed, or
/// popped (restoring the funnel) when the path steps back, so `Hom(hist ∪ τ) = Hom(Hom(hist) ∪ τ)`
/// holds by construction and a step costs what it crosses, not the whole history. Cloning is a
/// plain copy, which is how callers try a candidate without committing it.
#[derive(Clone, Debug)]
pub struct TetherState {
    space: Arc<FreeSpace>,
    history: Vec<Vec2>,
    /// The reduced sleeve: free triangles from the anchor's to the robot's.
    sleeve: Vec<u32>,
    levels: Vec<Level>,
    funnel: Funnel,
    winding: Vec<f64>,
    /// Per centre, the robot's angle about it in turns ([`angle_turns`]): the next segment's
    /// winding starts from it, so an extension takes one `atan2` per centre, not two.
    end_turns: Vec<f64>,
    /// The persistent drawing after each vertex of the funnel's fixed path, made when first read:
    /// the fixed path changes only at its end, so a search's tethers that extend one another draw
    /// their common prefix once, and copies share it ([`Drawings`]).
    drawn: Drawings,
}

/// The drawings after each prefix of a fixed path, as a persistent stack: a node per vertex, the
/// tip the whole path's. Copies of a tether share the nodes (a copy is one pointer, not a drawing
/// per vertex), and a node stays in a tether only while its prefix does (a crossing that pops the
/// fixed path drops the nodes past it), so every tether that holds a node has its prefix.
#[derive(Clone, Debug)]
struct Drawings(Arc<DrawnNode>);

#[derive(Debug)]
struct DrawnNode {
    /// The drawing after `fixed()[..=depth]`, made when first read.
    cell: OnceLock<Drawn>,
    depth: usize,
    parent: Option<Arc<DrawnNode>>,
}

impl Drop for DrawnNode {
    /// One node at a time: a long chain dropped at once must not recurse once per vertex.
    fn drop(&mut self) {
        let mut next = self.parent.take();
        while let Some(node) = next {
            next = Arc::try_unwrap(node).ok().and_then(|mut n| n.parent.take());
        }
    }
}

impl Drawings {
    /// The anchor's node.
    fn new() -> Self {
        Self(Arc::new(DrawnNode { cell: OnceLock::new(), depth: 0, parent: None }))
    }

    /// Nodes for a fixed path of `len ≥ 1` vertices after a crossing that popped or pushed it:
    /// the popped ones dropped, the pushed ones new.
    fn resize(&mut self, len: usize) {
        while self.0.depth + 1 > len {
            let Some(parent) = self.0.parent.clone() else { break };
            self.0 = parent;
        }
        while self.0.depth + 1 < len {
            let parent = self.0.clone();
            self.0 = Arc::new(DrawnNode { cell: OnceLock::new(), depth: parent.depth + 1, parent: Some(parent) });
        }
    }
}

impl TetherState {
    /// A tether anchored at `anchor` with the robot at the anchor.
    pub fn new(space: Arc<FreeSpace>, anchor: Vec2) -> Result<Self, TopoError> {
        let t = space.locate(anchor)?;
        let winding = vec![0.0; space.centers().len()];
        let end_turns = space.centers().iter().map(|&o| angle_turns(anchor, o)).collect();
        Ok(Self {
            space,
            history: vec![anchor],
            sleeve: vec![t],
            levels: Vec::new(),
            funnel: Funnel::new(anchor),
            winding,
            end_turns,
            drawn: Drawings::new(),
        })
    }

    /// The tether after the robot executed `path` from its first point (the anchor).
    pub fn from_path(space: Arc<FreeSpace>, path: &[Vec2]) -> Result<Self, TopoError> {
        let mut s = Self::new(space, *path.first().ok_or(TopoError::EmptyPath)?)?;
        s.extend(&path[1..])?;
        Ok(s)
    }

    /// Appends the motion from the robot's position through `points` (a leading point equal to
    /// the current position is skipped). On error the state is unchanged; segment indices in the
    /// error count from the robot's current position.
    pub fn extend(&mut self, points: &[Vec2]) -> Result<(), TopoError> {
        let start = self.end();
        let points = if points.first() == Some(&start) { &points[1..] } else { points };
        if points.is_empty() {
            return Ok(());
        }
        // Walk first, commit after: an error leaves the state as it was.
        let mut crossings = Vec::with_capacity(8 * points.len());
        let mut t = *self.sleeve.last().unwrap_or(&0);
        let mut prev = start;
        for (i, &q) in points.iter().enumerate() {
            t = self.space.walk(prev, q, t, i, &mut |from, to, edge| crossings.push((from, to, edge)))?;
            prev = q;
        }
        for (from, to, edge) in crossings {
            self.cross(from, to, edge);
            // Each crossing only pops or only pushes the fixed path, so its drawings up to the
            // common prefix stay valid.
            self.drawn.resize(self.funnel.fixed().len());
        }
        // `winding_vector(seg)`, with the start's angles kept from the last extension (none
        // kept: a [`SearchTether`], which tracks no winding).
        let space = &*self.space;
        if !self.end_turns.is_empty() {
            let mut seg = Vec::with_capacity(points.len() + 1);
            seg.push(start);
            seg.extend_from_slice(points);
            let last = seg[seg.len() - 1];
            let turns = cut_turns(&seg, space.centers(), space.cuts());
            for (((w, e), &o), n) in self.winding.iter_mut().zip(&mut self.end_turns).zip(space.centers()).zip(turns) {
                let t = angle_turns(last, o);
                *w += t - *e + n as f64;
                *e = t;
            }
        }
        self.history.extend_from_slice(points);
        Ok(())
    }

    /// Crossing from triangle `from` into `to` through `from`'s edge `edge`.
    fn cross(&mut self, from: u32, to: u32, edge: usize) {
        let space = &*self.space;
        let vert = |v: u32| space.vertex(v);
        if reduce_push(&mut self.sleeve, to) {
            if let Some(level) = self.levels.pop() {
                self.funnel.undo_to(level.mark);
            }
            return;
        }
        // Leaving `from` across its edge u→v (interior on the left), v is on the traveller's left.
        let tri = space.triangle(from);
        let (right, left) = (tri[edge], tri[(edge + 1) % 3]);
        let mark = self.funnel.mark();
        match self.levels.last() {
            None => {
                self.funnel.add(Side::Left, left, &vert);
                self.funnel.add(Side::Right, right, &vert);
            }
            Some(prev) if prev.left == left => self.funnel.add(Side::Right, right, &vert),
            Some(prev) if prev.right == right => self.funnel.add(Side::Left, left, &vert),
            // Consecutive portals are two edges of one triangle and always share an endpoint.
            Some(_) => unreachable!("consecutive portals share no vertex"),
        }
        self.levels.push(Level { left, right, mark });
    }

    /// The anchor.
    pub fn anchor(&self) -> Vec2 {
        self.history[0]
    }

    /// The robot's current position (end of the history).
    pub fn end(&self) -> Vec2 {
        *self.history.last().unwrap_or(&self.history[0])
    }

    /// The executed history, anchor first.
    pub fn history(&self) -> &[Vec2] {
        &self.history
    }

    /// The triangulated free space this tether lives in.
    pub fn space(&self) -> &Arc<FreeSpace> {
        &self.space
    }

    /// Winding vector of the history (equal to that of the taut tether: same class, same ends).
    pub fn winding(&self) -> &[f64] {
        &self.winding
    }

    /// `max_i |W_i|` of the history.
    pub fn max_abs_winding(&self) -> f64 {
        crate::max_abs(&self.winding)
    }

    /// Whether the tether winds `≥ threshold` around some obstacle.
    pub fn is_tangled(&self, threshold: f64) -> bool {
        crate::is_tangled(&self.winding, threshold)
    }

    /// The exact homotopy class of the history.
    pub fn homotopy_key(&self) -> HomotopyKey {
        HomotopyKey(self.sleeve.clone())
    }

    /// The taut tether: the shortest path from the anchor to the robot homotopic to the history,
    /// anchor and robot included (at least two points; `[anchor, anchor]` before any motion).
    pub fn taut(&self) -> Vec<Vec2> {
        let mut out = Vec::new();
        self.taut_into(&mut out);
        out
    }

    /// [`TetherState::taut`] into a reused buffer.
    pub fn taut_into(&self, out: &mut Vec<Vec2>) {
        let space = &*self.space;
        let mut ids = Vec::new();
        self.funnel.path_to(self.end(), &|v| space.vertex(v), &mut ids);
        space.draw_tether(self.anchor(), &ids[1..], self.end(), out);
    }

    /// The angle (radians) the taut tether turns on each obstacle while in contact with it, in
    /// scene order (issue 20): on a circle, the arc it wraps (the sum of its drawn bends there);
    /// at a box corner, the turn at the corner. The capstan equation's θ per obstacle.
    pub fn wrap_angles(&self) -> Vec<f64> {
        let (mut pts, mut on) = (Vec::new(), Vec::new());
        self.draw_at(self.end(), &mut pts, &mut on);
        self.wraps_of(&pts, &on)
    }

    /// The taut length and the total wrap angle (the capstan equation's θ), from one drawing of
    /// the taut tether.
    pub fn length_and_wrap(&self) -> (f64, f64) {
        let r = self.reading();
        (r.length, r.wrap)
    }

    /// The taut length, wrap angle and last free piece, from one drawing of the taut tether.
    pub fn reading(&self) -> TautReading {
        self.read_drawn(self.end())
    }

    /// [`TetherState::length_and_wrap`] as they would be with the robot at `x` instead of its
    /// position, where `x` lies in the last triangle of the sleeve (so the class is the same);
    /// `None` where it does not. A search over many points of one class (Topo-A*'s lattice
    /// states) reads them from one tether.
    pub fn length_and_wrap_at(&self, x: Vec2) -> Option<(f64, f64)> {
        self.reading_at(x).map(|r| (r.length, r.wrap))
    }

    /// [`TetherState::reading`] with the robot at `x` instead, where `x` lies in the last triangle
    /// of the sleeve; `None` where it does not.
    pub fn reading_at(&self, x: Vec2) -> Option<TautReading> {
        self.holds(x).then(|| self.read_drawn(x))
    }

    /// Whether `x` lies in the last triangle of the sleeve: a move there from the tether's end, or
    /// a chain of such moves, crosses no edge, so [`TetherState::reading_at`] reads the tether
    /// moved there.
    pub fn holds(&self, x: Vec2) -> bool {
        self.sleeve.last().is_some_and(|&t| self.space.holds(t, x))
    }

    fn read_drawn(&self, x: Vec2) -> TautReading {
        self.read_drawn_with(x, false).0
    }

    fn read_drawn_with(&self, x: Vec2, contacts: bool) -> (TautReading, Option<Vec<Contact>>) {
        let space = &*self.space;
        let mut ids = Vec::new();
        self.funnel.chain_to(x, &|v| space.vertex(v), &mut ids);
        let (length, wrap, before, contacts) = space.length_and_wrap_on(self.drawn_fixed(), &ids, x, contacts);
        (TautReading { length, wrap, last_piece: x - before }, contacts)
    }

    /// [`TetherState::reading`], and the taut tether's contacts, anchor first: each run of its
    /// bends on one obstacle (for [`crate::ContactStacks::start`]; `None` where a bend lies on no
    /// obstacle), drawn once for both.
    pub fn reading_and_contacts(&self) -> (TautReading, Option<Vec<Contact>>) {
        self.read_drawn_with(self.end(), true)
    }

    /// [`TetherState::reading_at`], and with `contacts` the contacts there
    /// ([`TetherState::reading_and_contacts`]).
    pub fn reading_at_with(&self, x: Vec2, contacts: bool) -> Option<(TautReading, Option<Vec<Contact>>)> {
        self.holds(x).then(|| self.read_drawn_with(x, contacts))
    }

    /// [`TetherState::reading_and_contacts`]' contacts.
    pub fn contacts(&self) -> Option<Vec<Contact>> {
        self.reading_and_contacts().1
    }

    /// The persistent drawing of the anchor and the funnel's fixed path, drawing the vertices
    /// not drawn yet.
    fn drawn_fixed(&self) -> &Drawn {
        let space = &*self.space;
        let fixed = self.funnel.fixed();
        // Nodes are drawn root first, so the ones not drawn yet are the tip and its nearest
        // ancestors.
        let mut pending = Vec::new();
        let mut node: &DrawnNode = &self.drawn.0;
        while node.cell.get().is_none() {
            pending.push(node);
            let Some(parent) = &node.parent else { break };
            node = parent;
        }
        for n in pending.into_iter().rev() {
            let d = match &n.parent {
                None => space.draw_start(self.anchor()),
                Some(p) => space.draw_on(p.cell.get().expect("drawn root first"), &fixed[n.depth..=n.depth]),
            };
            let _ = n.cell.set(d);
        }
        self.drawn.0.cell.get().expect("just drawn")
    }

    /// Per obstacle, the angle a drawn tether (`pts`, the obstacle each bends on) turns on it.
    fn wraps_of(&self, pts: &[Vec2], on: &[u32]) -> Vec<f64> {
        let mut wrap = vec![0.0; self.space.centers().len()];
        for k in 1..pts.len().saturating_sub(1) {
            if let Some(w) = wrap.get_mut(on[k] as usize) {
                *w += bend_angle(pts[k - 1], pts[k], pts[k + 1]);
            }
        }
        wrap
    }

    /// The drawn taut tether (and the obstacle each point bends on) with the robot at `x`, which
    /// must lie in the sleeve's last triangle.
    fn draw_at(&self, x: Vec2, pts: &mut Vec<Vec2>, on: &mut Vec<u32>) {
        let space = &*self.space;
        let mut ids = Vec::new();
        self.funnel.path_to(x, &|v| space.vertex(v), &mut ids);
        space.draw_tether_on(self.anchor(), &ids[1..], x, pts, on);
    }

    /// `e^{μθ}` with θ the total wrap angle ([`TetherState::wrap_angles`]): by the capstan
    /// equation, the tension the robot must pull with to slide a tether held at tension 1 at
    /// the anchor, with Coulomb friction μ at every contact.
    pub fn capstan_ratio(&self, mu: f64) -> f64 {
        (mu * self.wrap_angles().iter().sum::<f64>()).exp()
    }

    /// Length of the taut tether.
    pub fn taut_length(&self) -> f64 {
        polyline_length(&self.taut())
    }

    /// The longest the taut tether gets while the robot follows `path` from its position (its
    /// length now included; a leading point equal to the position is skipped): what a tether
    /// length budget (Kim, Bhattacharya & Kumar 2014) must hold at every instant.
    ///
    /// Checking the vertices is exact, not a sampling: while the robot moves along one straight
    /// segment the taut length is `c + |p − v|` with `v` the last bend, convex in `p`, and where
    /// the tether gains or loses a bend the old and new last bends lie on one line through `p`, so
    /// the slope is continuous there: the length is convex along the whole segment and largest at
    /// one of its ends. The state is unchanged.
    pub fn max_taut_length_along(&self, path: &[Vec2]) -> Result<f64, TopoError> {
        let mut t = self.for_search();
        let mut longest = t.taut_length();
        let path = if path.first() == Some(&self.end()) { &path[1..] } else { path };
        for &p in path {
            t.extend(&[p])?;
            longest = longest.max(t.taut_length());
        }
        Ok(longest)
    }

    /// The largest capstan ratio `e^{μθ}` ([`TetherState::capstan_ratio`]) of the taut tether at
    /// the vertices of `path` after the robot's position (a leading point equal to it is skipped;
    /// the ratio now where there are none), as the robot follows it: what the capstan veto checks
    /// at every vertex. The state is unchanged.
    pub fn max_capstan_ratio_along(&self, path: &[Vec2], mu: f64) -> Result<f64, TopoError> {
        let path = if path.first() == Some(&self.end()) { &path[1..] } else { path };
        if path.is_empty() {
            return Ok(self.capstan_ratio(mu));
        }
        let mut t = self.for_search();
        let mut largest = f64::NEG_INFINITY;
        for &p in path {
            t.extend(&[p])?;
            largest = largest.max(t.capstan_ratio(mu));
        }
        Ok(largest)
    }

    /// A copy for searches that keep a tether per state: the same class, winding vector and taut
    /// tether, at the cost of the sleeve alone, because it forgets the executed path: its
    /// [`TetherState::history`] is the anchor, the robot's position and what is appended later.
    pub fn search_copy(&self) -> TetherState {
        self.copy_sleeve(self.winding.clone(), self.end_turns.clone())
    }

    /// A [`SearchTether`] of this tether: a search copy without the winding vector.
    pub fn for_search(&self) -> SearchTether {
        SearchTether(self.copy_sleeve(Vec::new(), Vec::new()))
    }

    fn copy_sleeve(&self, winding: Vec<f64>, end_turns: Vec<f64>) -> TetherState {
        let history = if self.history.len() > 1 { vec![self.anchor(), self.end()] } else { vec![self.anchor()] };
        TetherState {
            space: self.space.clone(),
            history,
            sleeve: with_room(&self.sleeve),
            levels: with_room(&self.levels),
            funnel: self.funnel.copy_with_room(),
            winding,
            end_turns,
            drawn: self.drawn.clone(),
        }
    }
}

/// What a search reads of a taut tether: enough to bound it after later moves without reading it
/// again.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TautReading {
    /// The taut length.
    pub length: f64,
    /// The total wrap angle.
    pub wrap: f64,
    /// The last free piece, from the last bend (or the anchor) to the robot; zero where the robot
    /// is at the anchor.
    pub last_piece: Vec2,
}

/// A search's tether ([`TetherState::for_search`]): the class, taut tether, length and wrap of a
/// [`TetherState::search_copy`], without its winding vector. The searches that keep a tether per
/// state track the winding themselves, and an extension then skips an `atan2` per obstacle and
/// point; having no winding to offer, it cannot be read stale.
#[derive(Clone, Debug)]
pub struct SearchTether(TetherState);

impl SearchTether {
    /// [`TetherState::extend`].
    pub fn extend(&mut self, points: &[Vec2]) -> Result<(), TopoError> {
        self.0.extend(points)
    }

    /// A copy at the cost of the sleeve alone ([`TetherState::search_copy`]).
    pub fn copy(&self) -> SearchTether {
        self.0.for_search()
    }

    /// [`TetherState::end`].
    pub fn end(&self) -> Vec2 {
        self.0.end()
    }

    /// [`TetherState::space`].
    pub fn space(&self) -> &Arc<FreeSpace> {
        self.0.space()
    }

    /// [`TetherState::homotopy_key`].
    pub fn homotopy_key(&self) -> HomotopyKey {
        self.0.homotopy_key()
    }

    /// The exact class as [`TetherState::homotopy_key`] holds it, without a copy: equal for two
    /// tethers in one free space exactly where their keys are.
    pub fn sleeve(&self) -> &[u32] {
        &self.0.sleeve
    }

    /// [`TetherState::taut`].
    pub fn taut(&self) -> Vec<Vec2> {
        self.0.taut()
    }

    /// [`TetherState::taut_length`].
    pub fn taut_length(&self) -> f64 {
        self.0.taut_length()
    }

    /// [`TetherState::length_and_wrap`].
    pub fn length_and_wrap(&self) -> (f64, f64) {
        self.0.length_and_wrap()
    }

    /// The taut length, wrap angle and last free piece, from one drawing.
    pub fn reading(&self) -> TautReading {
        self.0.reading()
    }

    /// [`SearchTether::reading`] with the robot at `x` instead, where `x` lies in the last triangle
    /// of the sleeve ([`TetherState::length_and_wrap_at`]); `None` where it does not.
    pub fn reading_at(&self, x: Vec2) -> Option<TautReading> {
        self.0.reading_at(x)
    }

    /// [`TetherState::reading_and_contacts`].
    pub fn reading_and_contacts(&self) -> (TautReading, Option<Vec<Contact>>) {
        self.0.reading_and_contacts()
    }

    /// [`TetherState::reading_at_with`].
    pub fn reading_at_with(&self, x: Vec2, contacts: bool) -> Option<(TautReading, Option<Vec<Contact>>)> {
        self.0.reading_at_with(x, contacts)
    }

    /// [`TetherState::contacts`].
    pub fn contacts(&self) -> Option<Vec<Contact>> {
        self.0.contacts()
    }

    /// [`TetherState::holds`].
    pub fn holds(&self, x: Vec2) -> bool {
        self.0.holds(x)
    }

    /// [`TetherState::capstan_ratio`].
    pub fn capstan_ratio(&self, mu: f64) -> f64 {
        self.0.capstan_ratio(mu)
    }
}

/// Whether a tether of taut length and total wrap angle `(length, wrap)`
/// ([`TetherState::length_and_wrap`]) keeps within a length budget and slides under a capstan
/// veto (`None`: no such limit).
pub fn within_limits(limit: Option<f64>, capstan: Option<CapstanVeto>, (length, wrap): (f64, f64)) -> bool {
    within_tether_length(limit, length) && capstan.is_none_or(|c| c.allows_wrap(wrap))
}

/// Whether a taut tether of `length` keeps within a length budget (`None`: no budget). The budget
/// allows rounding of 1e-9 relative, so a planner's path at the budget passes the benchmark's
/// check of the same length.
pub fn within_tether_length(limit: Option<f64>, length: f64) -> bool {
    limit.is_none_or(|l| length <= l * (1.0 + 1e-9))
}

/// The capstan (snag) veto (issue 20): a tether passes only if its capstan ratio `e^{μθ}`
/// ([`TetherState::capstan_ratio`]) stays below `max_ratio`: by the capstan equation, the robot
/// then pulls at most `max_ratio` times the anchor's tension to slide it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CapstanVeto {
    /// Coulomb friction coefficient at the contacts.
    pub mu: f64,
    /// The largest tension ratio allowed (> 1).
    pub max_ratio: f64,
}

impl Default for CapstanVeto {
    /// μ = 0.3 (a rope on rock), K = 5: issue 20's benchmark setting.
    fn default() -> Self {
        Self { mu: 0.3, max_ratio: 5.0 }
    }
}

impl CapstanVeto {
    /// Whether `tether` slides: `e^{μθ} < max_ratio`.
    pub fn allows(&self, tether: &TetherState) -> bool {
        self.allows_wrap(tether.wrap_angles().iter().sum())
    }

    /// Whether a tether wrapping its obstacles by a total angle `wrap` (radians) slides.
    pub fn allows_wrap(&self, wrap: f64) -> bool {
        (self.mu * wrap).exp() < self.max_ratio
    }

    /// The first invalid field (`"mu"`, `"max_ratio"`), its value and what it must be; `None`
    /// when both are valid.
    pub fn invalid(&self) -> Option<(&'static str, f64, &'static str)> {
        if !(self.mu.is_finite() && self.mu >= 0.0) {
            return Some(("mu", self.mu, "a finite number ≥ 0"));
        }
        if self.max_ratio.is_nan() || self.max_ratio <= 1.0 {
            return Some(("max_ratio", self.max_ratio, "a number > 1"));
        }
        None
    }
}

/// Whether `tether` passes an optional capstan veto (always, without one).
pub fn slides(capstan: Option<CapstanVeto>, tether: &TetherState) -> bool {
    capstan.is_none_or(|c| c.allows(tether))
}

/// The taut tether of a polyline (shortest homotopic path with the same endpoints).
pub fn taut_tether(space: Arc<FreeSpace>, path: &[Vec2]) -> Result<Vec<Vec2>, TopoError> {
    Ok(TetherState::from_path(space, path)?.taut())
}
