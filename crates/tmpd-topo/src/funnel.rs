//! The funnel algorithm (Lee & Preparata; Hershberger & Snoeyink) over a sleeve of portals, with
//! an undo log so that a sleeve that shrinks restores the funnel exactly.
//!
//! The funnel is the fixed taut path up to its apex plus two convex chains from the apex to the
//! current portal's endpoints. Adding a portal endpoint pops the chain on its side while it would
//! no longer be convex; if the chain empties, the apex advances along the other chain past every
//! vertex the new endpoint is no longer visible around. Every change is logged, so popping a sleeve
//! level undoes exactly its changes: `Hom(hist ∪ τ)` costs work proportional to what `τ` crosses.

use crate::freespace::orient;
use tmpd_geom::Vec2;

/// Id of the anchor point in chains (all other ids are triangulation vertices).
pub(crate) const ANCHOR: u32 = u32::MAX;

/// Which chain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Side {
    Left = 0,
    Right = 1,
}

impl Side {
    fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }
    /// +1 for left: the left chain turns counter-clockwise.
    fn sign(self) -> f64 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }
}

#[derive(Clone, Debug, Default)]
struct Chain {
    items: Vec<u32>,
    /// Items before `lo` have been absorbed into the fixed path (kept for undo).
    lo: usize,
}

impl Chain {
    fn len(&self) -> usize {
        self.items.len() - self.lo
    }
}

#[derive(Clone, Copy, Debug)]
enum Op {
    Push(Side),
    Pop(Side, u32),
    Advance(Side),
}

/// A copy of `v` with room for a search's extension (a quarter more, and 32 at least).
pub(crate) fn with_room<T: Copy>(v: &[T]) -> Vec<T> {
    let mut out = Vec::with_capacity(v.len() + (v.len() / 4).max(32));
    out.extend_from_slice(v);
    out
}

/// Funnel state with an undo log.
#[derive(Clone, Debug)]
pub(crate) struct Funnel {
    anchor: Vec2,
    /// Fixed taut path; `path[0] = ANCHOR`, the last entry is the apex.
    path: Vec<u32>,
    chains: [Chain; 2],
    log: Vec<Op>,
}

impl Funnel {
    pub fn new(anchor: Vec2) -> Self {
        Self { anchor, path: vec![ANCHOR], chains: Default::default(), log: Vec::new() }
    }

    /// A copy with room to grow: a search extends its copies at once, and a copy made to its
    /// length would move every vector on its first push.
    pub fn copy_with_room(&self) -> Self {
        let chain = |c: &Chain| Chain { items: with_room(&c.items), lo: c.lo };
        Self {
            anchor: self.anchor,
            path: with_room(&self.path),
            chains: [chain(&self.chains[0]), chain(&self.chains[1])],
            log: with_room(&self.log),
        }
    }

    /// Current length of the undo log (a mark to [`Funnel::undo_to`]).
    pub fn mark(&self) -> usize {
        self.log.len()
    }

    fn apex(&self) -> u32 {
        *self.path.last().unwrap_or(&ANCHOR)
    }

    fn pos(&self, id: u32, vert: &impl Fn(u32) -> Vec2) -> Vec2 {
        if id == ANCHOR { self.anchor } else { vert(id) }
    }

    /// Adds the portal endpoint `x` (a vertex id) on `side`.
    pub fn add(&mut self, side: Side, x: u32, vert: &impl Fn(u32) -> Vec2) {
        let (s, o, sign) = (side as usize, side.other() as usize, side.sign());
        let px = vert(x);
        while self.chains[s].len() > 0 {
            let ch = &self.chains[s];
            let last = ch.items[ch.items.len() - 1];
            let prev = if ch.len() >= 2 { ch.items[ch.items.len() - 2] } else { self.apex() };
            if sign * orient(self.pos(prev, vert), vert(last), px) <= 0.0 {
                self.chains[s].items.pop();
                self.log.push(Op::Pop(side, last));
            } else {
                break;
            }
        }
        if self.chains[s].len() == 0 {
            while self.chains[o].len() > 0 {
                let next = self.chains[o].items[self.chains[o].lo];
                if sign * orient(self.pos(self.apex(), vert), vert(next), px) < 0.0 {
                    self.chains[o].lo += 1;
                    self.path.push(next);
                    self.log.push(Op::Advance(side.other()));
                } else {
                    break;
                }
            }
        }
        self.chains[s].items.push(x);
        self.log.push(Op::Push(side));
    }

    /// Undoes every change made since `mark`.
    pub fn undo_to(&mut self, mark: usize) {
        while self.log.len() > mark {
            match self.log.pop() {
                Some(Op::Push(s)) => {
                    self.chains[s as usize].items.pop();
                }
                Some(Op::Pop(s, v)) => self.chains[s as usize].items.push(v),
                Some(Op::Advance(s)) => {
                    self.chains[s as usize].lo -= 1;
                    self.path.pop();
                }
                None => break,
            }
        }
    }

    /// The fixed taut path: `ANCHOR`, then the vertices up to the apex. Only its end changes: an
    /// advance pushes a vertex, an undo pops it.
    pub fn fixed(&self) -> &[u32] {
        &self.path
    }

    /// The taut path from the anchor to the point `x` in the last triangle of the sleeve, as
    /// vertex ids (`ANCHOR` first; `x` itself not included), written to `out`. Read-only.
    pub fn path_to(&self, x: Vec2, vert: &impl Fn(u32) -> Vec2, out: &mut Vec<u32>) {
        out.clear();
        out.extend_from_slice(&self.path);
        self.chain_to(x, vert, out);
    }

    /// The part of [`Funnel::path_to`] after the fixed path (the apex to `x`), appended to `out`.
    pub fn chain_to(&self, x: Vec2, vert: &impl Fn(u32) -> Vec2, out: &mut Vec<u32>) {
        let left = &self.chains[Side::Left as usize];
        let right = &self.chains[Side::Right as usize];
        // As `add(Left, x)` would do: keep the left chain's convex prefix ...
        let mut j = left.len();
        while j > 0 {
            let last = left.items[left.lo + j - 1];
            let prev = if j >= 2 { left.items[left.lo + j - 2] } else { self.apex() };
            if orient(self.pos(prev, vert), vert(last), x) <= 0.0 { j -= 1 } else { break }
        }
        if j > 0 {
            out.extend_from_slice(&left.items[left.lo..left.lo + j]);
        } else {
            // ... or wrap around the right chain as far as x is hidden behind it.
            let mut apex = self.pos(self.apex(), vert);
            for &id in &right.items[right.lo..] {
                let p = vert(id);
                if orient(apex, p, x) < 0.0 {
                    out.push(id);
                    apex = p;
                } else {
                    break;
                }
            }
        }
    }
}
