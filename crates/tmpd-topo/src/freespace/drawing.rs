//! Drawing a taut tether: the funnel's bends are vertices of the walking polygons, inside the
//! obstacles; the drawn tether bends at the same vertices pushed back onto the obstacles, with
//! chords that dip too deep split and bends that no longer wrap their obstacle dropped.

use super::{FreeSpace, NONE};
use crate::Contact;
use std::sync::Arc;
use tmpd_geom::{Shape, Vec2};

/// A drawing in progress: the drawn points, each with the obstacle it bends on (`NONE` for the
/// anchor, the robot and points in free space). The drawing's steps act on it only through these,
/// so one implementation serves the plain drawing (a pair of vectors) and the persistent one
/// that searches extend ([`Drawn`]).
trait Stack {
    fn last(&self) -> Vec2;
    /// The last two points and the obstacle the last one bends on.
    fn last_two(&self) -> Option<(Vec2, Vec2, u32)>;
    fn pop(&mut self);
    fn push(&mut self, p: Vec2, o: u32);
}

struct Plain<'a> {
    pts: &'a mut Vec<Vec2>,
    on: &'a mut Vec<u32>,
}

impl Stack for Plain<'_> {
    fn last(&self) -> Vec2 {
        self.pts[self.pts.len() - 1]
    }
    fn last_two(&self) -> Option<(Vec2, Vec2, u32)> {
        match self.pts[..] {
            [.., a, b] => Some((a, b, self.on[self.on.len() - 1])),
            _ => None,
        }
    }
    fn pop(&mut self) {
        self.pts.pop();
        self.on.pop();
    }
    fn push(&mut self, p: Vec2, o: u32) {
        self.pts.push(p);
        self.on.push(o);
    }
}

/// One point of a persistent drawing, with the drawing's taut length up to it and, per obstacle,
/// the angle it has turned on that obstacle at the bends before it (summed in drawing order, as
/// [`crate::TetherState::wrap_angles`] does: the same values to the bit).
pub(crate) struct Bend {
    pt: Vec2,
    on: u32,
    length: f64,
    wraps: Arc<[f64]>,
    parent: Option<Arc<Bend>>,
}

impl std::fmt::Debug for Bend {
    /// The point alone: the chain below it can be long (and is printed by no one).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bend").field("pt", &self.pt).field("on", &self.on).field("length", &self.length).finish()
    }
}

impl Drop for Bend {
    /// Unlinks a long chain iteratively: a recursive drop could overflow the stack.
    fn drop(&mut self) {
        let mut next = self.parent.take();
        while let Some(b) = next {
            next = Arc::into_inner(b).and_then(|mut b| b.parent.take());
        }
    }
}

/// A persistent drawing after some of a taut path's vertices: later vertices extend it without
/// copying it, so a search whose tethers share a path prefix draws that prefix once.
#[derive(Clone, Debug)]
pub(crate) struct Drawn {
    top: Arc<Bend>,
    /// The obstacle of the last vertex drawn (`NONE` for the anchor).
    prev: u32,
}

/// A drawing that goes on from a persistent one without extending it: the points drawn after
/// `base` (which the drawing may pop back into), for a tether read once.
struct Finish<'a> {
    base: &'a Bend,
    tail: Vec<(Vec2, u32)>,
}

impl Stack for Finish<'_> {
    fn last(&self) -> Vec2 {
        self.tail.last().map_or(self.base.pt, |t| t.0)
    }
    fn last_two(&self) -> Option<(Vec2, Vec2, u32)> {
        match self.tail[..] {
            [.., (a, _), (b, o)] => Some((a, b, o)),
            [(b, o)] => Some((self.base.pt, b, o)),
            [] => self.base.parent.as_ref().map(|a| (a.pt, self.base.pt, self.base.on)),
        }
    }
    fn pop(&mut self) {
        if self.tail.pop().is_none()
            && let Some(parent) = &self.base.parent
        {
            self.base = parent;
        }
    }
    fn push(&mut self, p: Vec2, o: u32) {
        self.tail.push((p, o));
    }
}

impl Finish<'_> {
    /// The drawn length and the total wrap angle: `base`'s, then the tail's bends and segments
    /// added in drawing order, as [`Drawn`]'s pushes would.
    fn length_and_wrap(&self) -> (f64, f64) {
        let b = self.base;
        // A reading takes this once: on the stack where the scene is small enough.
        let mut room = [0.0; 64];
        let mut heap = Vec::new();
        let wraps = if b.wraps.len() <= room.len() {
            room[..b.wraps.len()].copy_from_slice(&b.wraps);
            &mut room[..b.wraps.len()]
        } else {
            heap.extend_from_slice(&b.wraps);
            &mut heap[..]
        };
        let mut length = b.length;
        let (mut before, mut last, mut last_on) = (b.parent.as_ref().map(|a| a.pt), b.pt, b.on);
        for &(p, o) in &self.tail {
            if let Some(a) = before
                && let Some(w) = wraps.get_mut(last_on as usize)
            {
                *w += bend_angle(a, last, p);
            }
            length += last.dist(p);
            (before, last, last_on) = (Some(last), p, o);
        }
        (length, wraps.iter().sum())
    }

    /// The contacts, anchor first: each run of bends on one obstacle; `None` where a bend lies on
    /// no obstacle, or a run turns both ways. Walked back from the robot; a bend in the persistent
    /// part is the one its drawing summed (the difference of its obstacle's wraps after and
    /// before it), so a long chain costs no arctangents.
    fn contacts(&self) -> Option<Vec<Contact>> {
        let chain =
            std::iter::successors(Some(self.base), |b| b.parent.as_deref()).map(|b| (b.pt, b.on, Some(&b.wraps)));
        let mut back = self.tail.iter().rev().map(|&(p, o)| (p, o, None)).chain(chain);
        let mut out: Vec<Contact> = Vec::new();
        let (Some(mut c), Some(mut b)) = (back.next(), back.next()) else { return Some(out) };
        for a in back {
            let on = b.1;
            if on == NONE {
                return None;
            }
            let side = (b.0 - a.0).cross(c.0 - b.0).signum();
            let bend = match (c.2, b.2) {
                (Some(wc), Some(wb)) => wc[on as usize] - wb[on as usize],
                _ => bend_angle(a.0, b.0, c.0),
            };
            match out.last_mut() {
                Some(run) if run.obstacle == on && c.1 == on => {
                    if side != run.side && bend > 0.0 {
                        return None;
                    }
                    run.wrap += bend;
                    (run.entry, run.dir_in) = (b.0, b.0 - a.0);
                }
                _ => out.push(Contact { obstacle: on, side, wrap: bend, entry: b.0, dir_in: b.0 - a.0, exit: b.0 }),
            }
            (c, b) = (b, a);
        }
        out.reverse();
        Some(out)
    }
}

impl Stack for Drawn {
    fn last(&self) -> Vec2 {
        self.top.pt
    }
    fn last_two(&self) -> Option<(Vec2, Vec2, u32)> {
        self.top.parent.as_ref().map(|a| (a.pt, self.top.pt, self.top.on))
    }
    fn pop(&mut self) {
        if let Some(parent) = self.top.parent.clone() {
            self.top = parent;
        }
    }
    fn push(&mut self, p: Vec2, o: u32) {
        let b = &self.top;
        // The bend at the last point is known now that the next one is.
        let wraps = match &b.parent {
            Some(a) if (b.on as usize) < b.wraps.len() => {
                let (on, bend) = (b.on as usize, bend_angle(a.pt, b.pt, p));
                b.wraps.iter().enumerate().map(|(i, &w)| if i == on { w + bend } else { w }).collect()
            }
            _ => b.wraps.clone(),
        };
        let length = b.length + b.pt.dist(p);
        self.top = Arc::new(Bend { pt: p, on: o, length, wraps, parent: Some(self.top.clone()) });
    }
}

impl FreeSpace {
    /// Draws a taut tether: `anchor`, the bends at vertices `ids` pushed back onto their obstacles,
    /// `end`. Pushing the bends out moves them off the walking polygons' tangents, and a walking
    /// chord may pass between an obstacle's polygon and the obstacle itself, so (1) a drawn chord
    /// that dips into an obstacle by more than the sagitta is split at points on that obstacle,
    /// and (2) a bend that no longer turns around its obstacle is dropped. Both edits stay between
    /// the polygons and the obstacles, so the class is unchanged.
    pub(crate) fn draw_tether(&self, anchor: Vec2, ids: &[u32], end: Vec2, out: &mut Vec<Vec2>) {
        let mut on = Vec::with_capacity(ids.len() + 2);
        self.draw_tether_on(anchor, ids, end, out, &mut on);
    }

    /// [`FreeSpace::draw_tether`], also giving for each drawn point the obstacle it bends on
    /// (`NONE` for the anchor, the robot and points in free space).
    pub(crate) fn draw_tether_on(&self, anchor: Vec2, ids: &[u32], end: Vec2, out: &mut Vec<Vec2>, on: &mut Vec<u32>) {
        out.clear();
        on.clear();
        let mut s = Plain { pts: out, on };
        self.push_bend(&mut s, anchor, NONE);
        let mut prev = NONE;
        self.draw_vertices(&mut s, &mut prev, ids);
        self.push_clear(&mut s, end, NONE, 0);
    }

    /// A persistent drawing of the anchor alone ([`FreeSpace::draw_on`] extends it).
    pub(crate) fn draw_start(&self, anchor: Vec2) -> Drawn {
        let wraps = vec![0.0; self.centers.len()].into();
        Drawn { top: Arc::new(Bend { pt: anchor, on: NONE, length: 0.0, wraps, parent: None }), prev: NONE }
    }

    /// `from` extended by the bends at vertices `ids`: the same drawing as
    /// [`FreeSpace::draw_tether_on`] of all the vertices at once, up to them.
    pub(crate) fn draw_on(&self, from: &Drawn, ids: &[u32]) -> Drawn {
        let mut s = from.clone();
        let mut prev = s.prev;
        self.draw_vertices(&mut s, &mut prev, ids);
        s.prev = prev;
        s
    }

    /// The length and total wrap angle (per-obstacle angles summed in scene order) of the tether
    /// drawn on from `from` through the vertices `ids` to `end`, the point it comes to `end` from
    /// (its last bend, or the anchor; `end` itself where it is the anchor), and with `contacts`
    /// its contacts ([`Finish::contacts`]), `from` left as it is.
    pub(crate) fn length_and_wrap_on(
        &self,
        from: &Drawn,
        ids: &[u32],
        end: Vec2,
        contacts: bool,
    ) -> (f64, f64, Vec2, Option<Vec<Contact>>) {
        let mut s = Finish { base: &from.top, tail: Vec::with_capacity(ids.len() + 4) };
        let mut prev = from.prev;
        self.draw_vertices(&mut s, &mut prev, ids);
        self.push_clear(&mut s, end, NONE, 0);
        let (length, wrap) = s.length_and_wrap();
        let contacts = if contacts { s.contacts() } else { None };
        (length, wrap, s.last_two().map_or(end, |(a, _, _)| a), contacts)
    }

    /// The bends at vertices `ids`; `prev` is the obstacle of the vertex drawn before them.
    fn draw_vertices(&self, s: &mut impl Stack, prev: &mut u32, ids: &[u32]) {
        for &v in ids {
            let obstacle = self.vert_obstacle[v as usize];
            // Chords between bends on one obstacle dip by the sagitta at most, by construction.
            if obstacle == NONE || obstacle != *prev {
                self.push_clear(s, self.verts_out[v as usize], obstacle, 0);
            } else {
                self.push_bend(s, self.verts_out[v as usize], obstacle);
            }
            *prev = obstacle;
        }
    }

    /// Appends `b` (on obstacle `ob`), splitting the chord from the last point where it dips into
    /// an obstacle.
    fn push_clear(&self, s: &mut impl Stack, b: Vec2, ob: u32, level: u32) {
        let a = s.last();
        // The depth bound stops a chord that rounding never clears from recursing forever.
        if level < 32
            && let Some((m, om)) = self.deepest_dip(a, b)
        {
            self.push_clear(s, m, om, level + 1);
            self.push_clear(s, b, ob, level + 1);
            return;
        }
        self.push_bend(s, b, ob);
    }

    /// Appends `p` (on obstacle `o`), then drops the bends before it that turn away from their
    /// obstacles.
    fn push_bend(&self, s: &mut impl Stack, p: Vec2, o: u32) {
        while let Some((a, b, ob)) = s.last_two() {
            if ob == NONE || (b - a).cross(p - b) * (b - a).cross(self.centers[ob as usize] - a) > 0.0 {
                break;
            }
            s.pop();
        }
        s.push(p, o);
    }

    /// Where to split the chord `a→b` (and on which obstacle) if it dips into an obstacle by
    /// more than the sagitta.
    fn deepest_dip(&self, a: Vec2, b: Vec2) -> Option<(Vec2, u32)> {
        let (lo, hi) = (a.min(b), a.max(b));
        let mut best = (-self.sagitta, None);
        for (i, shape) in self.shapes.iter().enumerate() {
            let (c, h) = match *shape {
                Shape::Circle { center, radius } => (center, Vec2::new(radius, radius)),
                Shape::Box { center, half_extents } => (center, half_extents),
            };
            if c.x + h.x < lo.x || c.x - h.x > hi.x || c.y + h.y < lo.y || c.y - h.y > hi.y {
                continue;
            }
            let d = shape.segment_sdf(a, b, 0.0);
            if d < best.0 {
                best = (d, Some(i));
            }
        }
        let i = best.1?;
        split_point(&self.shapes[i], a, b).map(|m| (m, i as u32))
    }
}

/// The angle (radians, ≥ 0) a drawn tether turns at `b` coming from `a` and going on to `c`: what
/// a bend adds to its obstacle's wrap.
pub(crate) fn bend_angle(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    let (u, v) = (b - a, c - b);
    u.cross(v).atan2(u.dot(v)).abs()
}

/// A point on `shape` between the chord `a→b` (which dips into it) and its boundary: on a circle,
/// the deepest point of the chord moved out radially; on a box, the corner (other than `a`, `b`)
/// with the least detour.
fn split_point(shape: &Shape, a: Vec2, b: Vec2) -> Option<Vec2> {
    match *shape {
        Shape::Circle { center, radius } => {
            let foot = a + (b - a) * tmpd_geom::query::closest_param(a, b, center);
            let d = foot - center;
            (d.norm() > 1e-12).then(|| center + d * (radius / d.norm()))
        }
        Shape::Box { center, half_extents: h } => [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .into_iter()
            .map(|(sx, sy)| center + Vec2::new(sx * h.x, sy * h.y))
            .filter(|c| c.dist(a) > 1e-12 && c.dist(b) > 1e-12)
            .min_by(|c, e| (c.dist(a) + c.dist(b)).total_cmp(&(e.dist(a) + e.dist(b)))),
    }
}
