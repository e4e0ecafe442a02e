//! Drawing a taut tether: the funnel's bends are vertices of the walking polygons, inside the
//! obstacles; the drawn tether bends at the same vertices pushed back onto the obstacles, with
//! chords that dip too deep split and bends that no longer wrap their obstacle dropped.

use super::{FreeSpace, NONE};
use tmpd_geom::{Shape, Vec2};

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
        self.push_bend(out, on, anchor, NONE);
        let mut prev = NONE;
        for &v in ids {
            let obstacle = self.vert_obstacle[v as usize];
            // Chords between bends on one obstacle dip by the sagitta at most, by construction.
            if obstacle == NONE || obstacle != prev {
                self.push_clear(out, on, self.verts_out[v as usize], obstacle, 0);
            } else {
                self.push_bend(out, on, self.verts_out[v as usize], obstacle);
            }
            prev = obstacle;
        }
        self.push_clear(out, on, end, NONE, 0);
    }

    /// Appends `b` (on obstacle `ob`), splitting the chord from the last point where it dips into
    /// an obstacle.
    fn push_clear(&self, out: &mut Vec<Vec2>, on: &mut Vec<u32>, b: Vec2, ob: u32, level: u32) {
        let a = out[out.len() - 1];
        // The depth bound stops a chord that rounding never clears from recursing forever.
        if level < 32
            && let Some((m, om)) = self.deepest_dip(a, b)
        {
            self.push_clear(out, on, m, om, level + 1);
            self.push_clear(out, on, b, ob, level + 1);
            return;
        }
        self.push_bend(out, on, b, ob);
    }

    /// Appends `p` (on obstacle `o`), then drops the bends before it that turn away from their
    /// obstacles.
    fn push_bend(&self, out: &mut Vec<Vec2>, on: &mut Vec<u32>, p: Vec2, o: u32) {
        while let [.., a, b] = out[..] {
            let ob = on[on.len() - 1];
            if ob == NONE || (b - a).cross(p - b) * (b - a).cross(self.centers[ob as usize] - a) > 0.0 {
                break;
            }
            out.pop();
            on.pop();
        }
        out.push(p);
        on.push(o);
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
