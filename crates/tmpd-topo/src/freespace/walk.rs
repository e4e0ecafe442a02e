//! Point location and the crossing walk: which free triangle holds a point, which triangle edges
//! a straight segment crosses, and the reduced sleeve of a polyline, its exact homotopy key.

use super::{FreeSpace, NONE, orient};
use crate::TopoError;
use spade::{Point2, PositionInTriangulation, Triangulation};
use tmpd_geom::Vec2;

impl FreeSpace {
    /// Whether `p` counts as strictly left of the directed edge `a→b`. A point exactly on the edge
    /// is assigned by a fixed rule per undirected edge (left of the lower-to-higher vertex id
    /// direction), so it belongs to exactly one of the two triangles sharing the edge.
    #[inline]
    fn left_of(&self, a: u32, b: u32, p: Vec2) -> bool {
        let o = orient(self.vertex(a), self.vertex(b), p);
        if o != 0.0 { o > 0.0 } else { a < b }
    }

    /// The free triangle containing `p` (by the edge tie rule).
    pub fn locate(&self, p: Vec2) -> Result<u32, TopoError> {
        let blocked = |obstacle| TopoError::PointBlocked { point: p, obstacle };
        if !p.is_finite() {
            return Err(TopoError::NonFinitePoint { point: p });
        }
        let t = match self.cdt.locate(Point2::new(p.x, p.y)) {
            PositionInTriangulation::OnFace(f) => self.face_map[f.index()],
            PositionInTriangulation::OnEdge(e) => {
                let e = self.cdt.directed_edge(e);
                let (a, b) = (e.from().fix().index() as u32, e.to().fix().index() as u32);
                let face = if self.left_of(a, b, p) { e.face() } else { e.rev().face() };
                face.as_inner().map_or(NONE, |f| self.face_map[f.index()])
            }
            PositionInTriangulation::OnVertex(v) => {
                let q = self.vertex(v.index() as u32);
                // Vertices lie on obstacles (or on the outer ring): report the obstacle touched.
                let near = (0..self.shapes.len())
                    .min_by(|&a, &b| self.shapes[a].sdf(q, 0.0).abs().total_cmp(&self.shapes[b].sdf(q, 0.0).abs()));
                return Err(blocked(near.filter(|&i| self.shapes[i].sdf(q, 0.0).abs() < 1e-6)));
            }
            _ => NONE,
        };
        if t == NONE {
            return Err(blocked(None));
        }
        match self.blocked_obstacle(t) {
            Some(obstacle) => Err(blocked(obstacle)),
            None => Ok(t),
        }
    }

    /// Whether triangle `t` holds `p` (by the edge tie rule, as [`FreeSpace::locate`] and the walk
    /// decide).
    pub(crate) fn holds(&self, t: u32, p: Vec2) -> bool {
        let v = self.triangle(t);
        (0..3).all(|i| self.left_of(v[i], v[(i + 1) % 3], p))
    }

    /// Walks the segment `p→q` starting in triangle `t` (which contains `p`), calling `cross(from,
    /// to, edge)` for every edge crossed; returns the triangle containing `q`.
    pub(crate) fn walk(
        &self,
        p: Vec2,
        q: Vec2,
        mut t: u32,
        segment: usize,
        cross: &mut impl FnMut(u32, u32, usize),
    ) -> Result<u32, TopoError> {
        // A NaN makes every orientation test false, which would read as touching a vertex.
        if let Some(&point) = [p, q].iter().find(|x| !x.is_finite()) {
            return Err(TopoError::NonFinitePoint { point });
        }
        // Far enough out, an orientation's products overflow to NaN, which reads as outside every
        // edge; no such point is in the scene.
        if q.x.abs().max(q.y.abs()) > 1e100 {
            return Err(TopoError::SegmentBlocked { segment, obstacle: None });
        }
        // The edge `t` was entered through (none in the first triangle): `q` is on its inner side
        // (`orient` is exactly antisymmetric and the tie rule gives each edge's two sides opposite
        // answers), so it needs no test.
        let mut back = usize::MAX;
        // A straight segment enters each triangle at most once when it starts in `t`; more steps
        // mean it did not, and a walk that is not along one line may cycle.
        for _ in 0..=self.cells.len() {
            let cell = &self.cells[t as usize];
            let v = cell.verts;
            let out_of = |i: usize| i != back && !self.left_of(v[i], v[(i + 1) % 3], q);
            let out = [out_of(0), out_of(1), out_of(2)];
            let exit = match out {
                [false, false, false] => return Ok(t),
                [true, false, false] => 0,
                [false, true, false] => 1,
                [false, false, true] => 2,
                _ => {
                    // Outside two edges i and i+1: the ray passes on one side of their shared vertex.
                    let i = (0..3).find(|&i| out[i] && out[(i + 1) % 3]).ok_or(TopoError::Degenerate { segment })?;
                    let o = orient(p, q, self.vertex(v[(i + 1) % 3]));
                    if o > 0.0 {
                        i
                    } else if o < 0.0 {
                        (i + 1) % 3
                    } else {
                        return Err(TopoError::Degenerate { segment });
                    }
                }
            };
            let n = cell.nbrs[exit];
            if n == NONE {
                return Err(TopoError::SegmentBlocked { segment, obstacle: None });
            }
            if let Some(obstacle) = self.blocked_obstacle(n) {
                return Err(TopoError::SegmentBlocked { segment, obstacle });
            }
            cross(t, n, exit);
            back = cell.back[exit] as usize;
            t = n;
        }
        Err(TopoError::WalkLost { segment })
    }

    /// The exact homotopy key of a polyline: its reduced sleeve, the free triangles it passes
    /// through with every immediate step back cancelled. Two paths with the same endpoints are
    /// homotopic in the free space iff their keys are equal.
    pub fn homotopy_key(&self, points: &[Vec2]) -> Result<HomotopyKey, TopoError> {
        let first = *points.first().ok_or(TopoError::EmptyPath)?;
        let mut sleeve = vec![self.locate(first)?];
        for (i, w) in points.windows(2).enumerate() {
            let t = *sleeve.last().unwrap_or(&NONE);
            self.walk(w[0], w[1], t, i, &mut |_, to, _| {
                reduce_push(&mut sleeve, to);
            })?;
        }
        Ok(HomotopyKey(sleeve))
    }
}

/// Pushes `to` onto a sleeve, or pops when it steps straight back (free reduction); returns
/// whether it popped.
pub(crate) fn reduce_push(sleeve: &mut Vec<u32>, to: u32) -> bool {
    if sleeve.len() >= 2 && sleeve[sleeve.len() - 2] == to {
        sleeve.pop();
        true
    } else {
        sleeve.push(to);
        false
    }
}

/// An exact homotopy class: the reduced sequence of free triangles a path passes through (a
/// reduced crossing word over the triangulation's edges). Comparable, hashable.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct HomotopyKey(pub Vec<u32>);
