//! A taut tether's contacts followed through straight moves of the robot, on the true shapes:
//! what Topo-RRT's bounds on the wrap angle take between readings, where a reading costs the
//! walk of the tether down a branch of the tree.
//!
//! The taut tether is the anchor, runs of bends on obstacles (its contacts), and the last free
//! piece to the robot; only that piece moves with the robot. It leaves the last contact along the
//! tangent from the robot (the shapes are convex), so over a move it turns by the angle between
//! the tangents before and after, and the last contact's wrap changes by that angle, up or down
//! by the side it wraps. Along a straight move the piece turns one way throughout, and two
//! events change the contacts, each found exactly where the robot crosses a line:
//! - the last contact lets go where its wrap comes down to zero: the robot crosses the line the
//!   tether comes into it along, and the piece then hangs from the contact before (or the anchor),
//!   whose wrap is what it was;
//! - the turning piece touches another obstacle: the robot crosses the line that touches the last
//!   contact and it (each on its side), and the obstacle becomes the last contact, from a wrap of
//!   zero. The obstacles it may touch are those whose bounding discs meet a convex superset of the
//!   region the piece sweeps (its box, and lines that leave it on one side); the touching line
//!   then decides exactly.
//!
//! A move whose piece turns too far is split in halves; one where the geometry leaves a doubt
//! (a tangent that does not exist, a line the robot crosses the wrong way) is not followed, and
//! the caller reads the tether instead.

use crate::FreeSpace;
use tmpd_geom::query::{SmallHull, bitangent, convex_meeting};
use tmpd_geom::{Shape, Vec2, atan2_approx};

/// A run of a taut tether's bends on one obstacle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// The obstacle (scene order).
    pub obstacle: u32,
    /// +1: the tether wraps it counter-clockwise (the obstacle on its left), −1 clockwise.
    pub side: f64,
    /// The angle its bends turn.
    pub wrap: f64,
    /// Its first bend.
    pub entry: Vec2,
    /// The direction the tether comes into it along (not normalised).
    pub dir_in: Vec2,
    /// Its last bend, where the tether leaves it.
    pub exit: Vec2,
}

/// A tether followed from a reading ([`ContactStacks::follow`]): its last contact, the robot, and
/// the contacts below, which the stacks hold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Followed {
    /// The last contact, its `exit` where the last piece leaves it now (`None`: the piece hangs
    /// from the anchor).
    top: Option<Contact>,
    /// The robot.
    x: Vec2,
    /// The contacts below the last: a cell of the stacks (`NONE`: none).
    below: u32,
    /// Their wraps' sum.
    wrap_below: f64,
}

impl Followed {
    /// The tether's wrap angle: its contacts' wraps summed.
    pub fn wrap(&self) -> f64 {
        self.wrap_below + self.top.map_or(0.0, |c| c.wrap)
    }

    /// The robot.
    pub fn end(&self) -> Vec2 {
        self.x
    }
}

const NONE: u32 = u32::MAX;
/// The most the piece may turn in one (part of a) move: the region it sweeps round a circle is
/// then bounded by the two tangents' meeting point, well within reach.
const MAX_TURN: f64 = 1.0;
/// How many times a move may be halved.
const MAX_SPLITS: u32 = 4;
/// Contacts that may come or go in one part of a move.
const MAX_EVENTS: usize = 8;
/// How close to another obstacle a contact may leave the tether before following stops: the drawn
/// tether's outlines are within 10⁻⁴ of the shapes.
const MARGIN: f64 = 1e-3;
/// The contacts below the last of every tether followed in one search: a persistent stack whose
/// cells the followed states share (a state is a handful of numbers and one cell's index).
#[derive(Clone, Debug)]
pub struct ContactStacks {
    anchor: Vec2,
    /// A contact, the cell below it, and the wraps below it summed.
    cells: Vec<(Contact, u32, f64)>,
}

/// Per obstacle of a free space, a disc round it and its box, by the box's low x: what the region
/// a piece sweeps is tested against first, from the first whose box may reach it (made once per
/// scene, with the triangulation).
#[derive(Clone, Debug)]
pub(crate) struct Discs {
    by_x: Vec<Disc>,
    /// Where to start for a region from each x: per bucket of width `bucket` from `x0`, the first
    /// disc whose box may reach the bucket (a table in place of a binary search a move).
    first: Vec<u32>,
    x0: f64,
    bucket: f64,
}

/// Buckets of [`Discs::first`].
const BUCKETS: usize = 64;

impl Discs {
    pub(crate) fn new(shapes: &[Shape]) -> Self {
        let mut by_x: Vec<Disc> = shapes
            .iter()
            .enumerate()
            .map(|(index, s)| {
                let (lo, hi) = s.aabb();
                let reach = match *s {
                    Shape::Circle { radius, .. } => radius,
                    Shape::Box { half_extents, .. } => half_extents.norm(),
                };
                let m = Vec2::new(MARGIN, MARGIN);
                Disc { center: s.center(), reach: reach + MARGIN, lo: lo - m, hi: hi + m, index: index as u32 }
            })
            .collect();
        by_x.sort_by(|a, b| a.lo.x.total_cmp(&b.lo.x));
        let width = by_x.iter().map(|d| d.hi.x - d.lo.x).fold(0.0, f64::max);
        let (x0, x1) = by_x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), d| (a.min(d.lo.x), b.max(d.hi.x)));
        let bucket = ((x1 - x0) / BUCKETS as f64).max(f64::MIN_POSITIVE);
        let first =
            (0..BUCKETS).map(|b| by_x.partition_point(|d| d.lo.x < x0 + bucket * b as f64 - width) as u32).collect();
        Self { by_x, first, x0, bucket }
    }

    /// The obstacles other than `own` whose discs may meet `region`.
    fn meeting<'a>(&'a self, region: &'a Region, own: u32) -> impl Iterator<Item = usize> + 'a {
        // The bucket at or below the region's low x (the first for a region left of them all, or
        // NaN; the last for one right of them).
        let b = ((region.lo.x - self.x0) / self.bucket).floor();
        let from = if b >= 0.0 { self.first[(b as usize).min(BUCKETS - 1)] as usize } else { 0 };
        let near = self.by_x[from..].iter().take_while(|d| d.lo.x <= region.hi.x);
        near.filter(move |d| d.index != own && region.may_meet(**d)).map(|d| d.index as usize)
    }
}

/// A shape's bounding disc (centre, radius) and box (low and high corners), grown by [`MARGIN`],
/// and its index.
#[derive(Clone, Copy, Debug)]
struct Disc {
    center: Vec2,
    reach: f64,
    lo: Vec2,
    hi: Vec2,
    index: u32,
}

/// A region's box, and lines with the whole region on their inner side (normals pointing in,
/// the normal's offset of the line, and its squared length): a superset of a convex region cheap
/// to test a disc against.
struct Region {
    lo: Vec2,
    hi: Vec2,
    lines: [(Vec2, f64, f64); 4],
    n: usize,
}

impl Region {
    /// The box of `pts`, and those of the lines (each through a point, along a direction) that
    /// leave every point of `pts` on one side.
    fn around(pts: &[Vec2], lines: [(Vec2, Vec2); 4]) -> Self {
        let (lo, hi) = pts.iter().fold((pts[0], pts[0]), |(lo, hi), &p| (lo.min(p), hi.max(p)));
        let mut out = Self { lo, hi, lines: [(Vec2::default(), 0.0, 0.0); 4], n: 0 };
        for (p, d) in lines {
            let nn = d.norm2();
            // A zero (or NaN) direction: no line.
            if nn.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                continue;
            }
            let normal = Vec2::new(-d.y, d.x);
            let (mut min, mut max) = (f64::INFINITY, f64::NEG_INFINITY);
            for &q in pts {
                let h = normal.dot(q - p);
                (min, max) = (min.min(h), max.max(h));
            }
            // Every point on one side (to within rounding): the region is on that side.
            let (off, eps) = (normal.dot(p), 1e-12 * nn.sqrt());
            if min >= -eps {
                out.lines[out.n] = (normal, off - eps, nn);
                out.n += 1;
            } else if max <= eps {
                out.lines[out.n] = (normal * -1.0, -off - eps, nn);
                out.n += 1;
            }
        }
        out
    }

    /// Whether the disc may meet the region: its box meets the region's, and it reaches the inner
    /// side of every line (compared squared, without the normal's length).
    fn may_meet(&self, d: Disc) -> bool {
        d.lo.x <= self.hi.x
            && d.hi.x >= self.lo.x
            && d.lo.y <= self.hi.y
            && d.hi.y >= self.lo.y
            && self.lines[..self.n].iter().all(|&(normal, off, nn)| {
                let h = normal.dot(d.center) - off;
                h >= 0.0 || h * h <= d.reach * d.reach * nn
            })
    }
}

/// What changes the contacts in a move: the last lets go, or the piece touches obstacle `j` (on
/// the line touching the last contact at the first point and it at the second).
#[derive(Clone, Copy)]
enum Event {
    LetGo,
    Touch(usize, Vec2, Vec2),
}

/// What one part of a move came to.
enum Part {
    Done,
    /// It turns the piece too far: halve it.
    Split,
    Doubt,
}

impl ContactStacks {
    /// Stacks for tethers anchored at `anchor`.
    pub fn new(anchor: Vec2) -> Self {
        Self { anchor, cells: Vec::new() }
    }

    /// A tether with the robot at `x` and these contacts (anchor first, as
    /// [`crate::TetherState::contacts`] gives them), to follow; `None` where its last piece
    /// does not leave the last contact's true shape along the drawn piece.
    pub fn start(&mut self, space: &FreeSpace, contacts: &[Contact], x: Vec2) -> Option<Followed> {
        // A run that turns by nothing has no side to follow.
        if contacts.iter().any(|c| c.wrap <= 0.0 || c.wrap.is_nan()) {
            return None;
        }
        let Some((&last, rest)) = contacts.split_last() else {
            return Some(Followed { top: None, x, below: NONE, wrap_below: 0.0 });
        };
        let shape = space.shapes().get(last.obstacle as usize)?;
        let pivot = shape.tangent_from(x, last.side)?;
        let (u, drawn) = (x - pivot, x - last.exit);
        if !(u.cross(drawn).abs() <= 0.01 * u.norm() * drawn.norm() && u.dot(drawn) > 0.0) {
            return None;
        }
        let (mut below, mut wrap_below) = (NONE, 0.0);
        for &c in rest {
            self.cells.push((c, below, wrap_below));
            below = (self.cells.len() - 1) as u32;
            wrap_below += c.wrap;
        }
        Some(Followed { top: Some(Contact { exit: pivot, ..last }), x, below, wrap_below })
    }

    /// The last free piece of tether `f`, from where it leaves its last contact (or the anchor)
    /// to the robot.
    pub fn last_piece(&self, f: &Followed) -> Vec2 {
        f.x - f.top.map_or(self.anchor, |c| c.exit)
    }

    /// The tether `f` after the robot's straight move to `to` (which keeps clear of every
    /// obstacle); `None` where a doubt stops following (module docs).
    pub fn follow(&mut self, space: &FreeSpace, f: &Followed, to: Vec2) -> Option<Followed> {
        let mut f = *f;
        self.follow_part(space, &mut f, to, 0).then_some(f)
    }

    fn follow_part(&mut self, space: &FreeSpace, f: &mut Followed, to: Vec2, splits: u32) -> bool {
        match self.part(space, f, to) {
            Part::Done => true,
            Part::Split if splits < MAX_SPLITS => {
                let mid = f.x.lerp(to, 0.5);
                self.follow_part(space, f, mid, splits + 1) && self.follow_part(space, f, to, splits + 1)
            }
            Part::Split | Part::Doubt => false,
        }
    }

    /// Follows `f` to `to`, contact by contact; `f` is left where it got to.
    fn part(&mut self, space: &FreeSpace, f: &mut Followed, to: Vec2) -> Part {
        let shapes = space.shapes();
        for _ in 0..MAX_EVENTS {
            let x = f.x;
            if x == to {
                return Part::Done;
            }
            // What the piece hangs from (the anchor as a circle of radius 0), and where it leaves
            // it before and after the move.
            let (shape, at, next) = match f.top {
                Some(c) => {
                    let shape = shapes[c.obstacle as usize];
                    let Some(next) = shape.tangent_from(to, c.side) else { return Part::Doubt };
                    (shape, c.exit, next)
                }
                None => (Shape::Circle { center: self.anchor, radius: 0.0 }, self.anchor, self.anchor),
            };
            let (u, v, e) = (x - at, to - next, to - x);
            // A piece of no length, or NaN: no direction to follow.
            if !(u.norm2() >= 1e-18 && v.norm2() >= 1e-18) {
                return Part::Doubt;
            }
            let turned = atan2_approx(u.cross(v), u.dot(v));
            if !turned.is_finite() {
                return Part::Doubt;
            }
            if turned.abs() > MAX_TURN {
                return Part::Split;
            }
            if turned == 0.0 {
                if let Some(c) = &mut f.top {
                    c.exit = next;
                }
                f.x = to;
                return Part::Done;
            }
            let omega = turned.signum();
            // The last contact lets go where its wrap comes down to zero.
            let mut first: Option<(f64, Event)> = None;
            if let Some(c) = f.top
                && c.wrap + c.side * turned <= 0.0
            {
                match crossing(x, e, c.entry, c.dir_in) {
                    Some(mu) if mu > -1e-9 && mu < 1.0 + 1e-9 => first = Some((mu.clamp(0.0, 1.0), Event::LetGo)),
                    _ => return Part::Doubt,
                }
            }
            // The region the piece sweeps: within the hull of its two positions and of the
            // shape's boundary between its two contacts (on a circle, within the tangents'
            // meeting point; on a box, its corners).
            let mut pts = [at, next, x, to, at, at, at, at];
            let k = match shape {
                // Where the tangents meet, on the piece's line before (a turn too small to place it
                // leaves the arc within rounding of the chord).
                Shape::Circle { .. } if at != next && turned.abs() > 1e-6 => {
                    pts[4] = at + u * ((next - at).cross(v) / u.cross(v));
                    5
                }
                Shape::Box { center, half_extents: h } if at != next => {
                    for (p, (sx, sy)) in pts[4..].iter_mut().zip([(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]) {
                        *p = center + Vec2::new(sx * h.x, sy * h.y);
                    }
                    8
                }
                _ => 4,
            };
            let pts = &pts[..k];
            let own = f.top.map_or(NONE, |c| c.obstacle);
            let side = f.top.map_or(1.0, |c| c.side);
            // The obstacles the piece may touch: those that may meet the region.
            let region = Region::around(pts, [(at, u), (next, v), (x, e), (at, next - at)]);
            for j in space.discs().meeting(&region, own) {
                let other = shapes[j];
                // The obstacles that pass may still be far: the touching line decides exactly
                // (the robot crosses it in the move where and only where the piece touches).
                let meets = || convex_meeting(&shapes[j..=j], SmallHull::of(pts).points(), MARGIN, None).next();
                if other.sdf(at, 0.0) <= MARGIN {
                    return Part::Doubt;
                }
                // A piece turning by ω meets it on its side ω, on the line that touches both.
                let Some((t_own, t_other)) = bitangent(&shape, side, &other, omega, 0.0) else {
                    if meets().is_some() {
                        return Part::Doubt;
                    }
                    continue;
                };
                if let Some(mu) = crossing(x, e, t_other, t_other - t_own)
                    && (0.0..=1.0).contains(&mu)
                    && first.is_none_or(|f| mu < f.0)
                {
                    first = Some((mu, Event::Touch(j, t_own, t_other)));
                }
            }
            match first {
                None => {
                    if let Some(c) = &mut f.top {
                        c.wrap += c.side * turned;
                        c.exit = next;
                    }
                    f.x = to;
                    return Part::Done;
                }
                // Lets go: the piece hangs from the contact below, as it was.
                Some((mu, Event::LetGo)) => {
                    f.x = x + e * mu;
                    if f.below == NONE {
                        (f.top, f.wrap_below) = (None, 0.0);
                        continue;
                    }
                    let (mut c, below, wrap_below) = self.cells[f.below as usize];
                    let Some(exit) = shapes[c.obstacle as usize].tangent_from(f.x, c.side) else {
                        return Part::Doubt;
                    };
                    c.exit = exit;
                    (f.top, f.below, f.wrap_below) = (Some(c), below, wrap_below);
                }
                // Touches obstacle j: the last contact's wrap is fixed at the touching line's.
                Some((mu, Event::Touch(j, t_own, t_other))) => {
                    let b = t_other - t_own;
                    let to_touch = atan2_approx(u.cross(b), u.dot(b));
                    if to_touch * omega < -1e-9 || to_touch.abs() > turned.abs() + 1e-9 {
                        return Part::Doubt;
                    }
                    if let Some(mut c) = f.top {
                        c.wrap += c.side * to_touch;
                        if c.wrap < 0.0 {
                            return Part::Doubt;
                        }
                        c.exit = t_own;
                        self.cells.push((c, f.below, f.wrap_below));
                        f.below = (self.cells.len() - 1) as u32;
                        f.wrap_below += c.wrap;
                    }
                    let entry = t_other;
                    f.top = Some(Contact { obstacle: j as u32, side: omega, wrap: 0.0, entry, dir_in: b, exit: entry });
                    f.x = x + e * mu;
                }
            }
        }
        Part::Doubt
    }
}

/// Where the move from `x` by `e` crosses the line through `p` along `d`, on the far side of `p`
/// (the parameter along the move); `None` where it does not (parallel, or behind `p`).
fn crossing(x: Vec2, e: Vec2, p: Vec2, d: Vec2) -> Option<f64> {
    let den = d.cross(e);
    let w = x - p;
    let (lambda, mu) = (w.cross(e) / den, w.cross(d) / den);
    (den != 0.0 && lambda > 0.0).then_some(mu)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::TetherState;
    use std::sync::Arc;

    #[test]
    fn a_followed_wrap_is_the_wrap_read_as_contacts_come_and_go() {
        // Random walks in the benchmark's scenes: wherever the contacts are followed, the wrap is
        // the tether's read there, through new contacts and ones that let go; where a doubt stops
        // following, it starts again from the tether.
        let mut k = 11u64;
        let mut uniform = move || {
            k = k.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (k >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut followed, mut stops, mut formed, mut let_go, mut worst) = (0, 0, 0, 0, 0.0f64);
        let base = tmpd_geom::base_map("dense2d").unwrap();
        for seed in 0..40 {
            // The benchmark's scenes: the base map's circles thinned, circles and boxes added.
            let scene = tmpd_geom::random_scene(&base, &tmpd_geom::SceneGenConfig::default(), seed);
            let space = Arc::new(FreeSpace::new(&scene).unwrap());
            let start = loop {
                let p = Vec2::new(1.8 * uniform() - 0.9, 1.8 * uniform() - 0.9);
                if scene.point_is_free(p, 0.03) {
                    break p;
                }
            };
            let mut t = TetherState::new(space.clone(), start).unwrap().for_search();
            let mut stacks = ContactStacks::new(start);
            let mut f = stacks.start(&space, &t.contacts().unwrap(), start);
            let mut depth = 0;
            for _ in 0..400 {
                let (a, d) = (std::f64::consts::TAU * uniform(), 0.02 + 0.06 * uniform());
                let (from, to) = (t.end(), t.end() + Vec2::new(a.cos(), a.sin()) * d);
                if scene.segment_clearance(from, to, 0.02) < 0.0 {
                    continue;
                }
                t.extend(&[to]).unwrap();
                let contacts = t.contacts().unwrap();
                let (read, now) = (t.reading().wrap, contacts.len());
                match f.and_then(|g| stacks.follow(&space, &g, to)) {
                    Some(g) => {
                        worst = worst.max((g.wrap() - read).abs());
                        assert_eq!(g.end(), to);
                        followed += 1;
                        formed += usize::from(now > depth);
                        let_go += usize::from(now < depth);
                        f = Some(g);
                    }
                    None => {
                        stops += 1;
                        f = stacks.start(&space, &contacts, to);
                    }
                }
                depth = now;
            }
        }
        eprintln!("{followed} followed, {formed} formed, {let_go} let go, {stops} stops, worst {worst}");
        assert!(worst < 5e-3, "a followed wrap {worst} off the one read");
        assert!(followed > 10_000 && formed > 100 && let_go > 100 && stops < followed / 50);
    }
}
