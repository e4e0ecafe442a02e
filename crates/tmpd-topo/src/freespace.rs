//! The free space of a scene as a constrained Delaunay triangulation, and walks of paths through it.
//!
//! Each obstacle becomes a convex polygon slightly *inside* it: a circle of radius `r` an n-gon of
//! radius `r − depth`, a box its corners pulled in by `depth`. A path that touches an obstacle
//! (clearance 0, or dipping in by less than `depth`) therefore never meets a triangulation vertex
//! or a constraint edge, so walks are never degenerate. All vertices lie on obstacle or outer
//! boundaries, so the dual graph of the free triangles has one independent cycle per hole: a
//! path's sequence of crossed triangles with immediate back-and-forth moves cancelled (the
//! *sleeve*) is its exact homotopy class
//! (see `shared/notes/taut-tether.md`).

use crate::TopoError;
use robust::{Coord, orient2d};
use serde::{Deserialize, Serialize};
use spade::{ConstrainedDelaunayTriangulation, Point2, PositionInTriangulation, Triangulation};
use tmpd_geom::{Scene, Shape, Vec2};

/// No triangle / free triangle marker.
const NONE: u32 = u32::MAX;
/// `blocked` value of triangles outside the bounds.
const OUTSIDE: u32 = u32::MAX - 1;

/// How obstacles are turned into polygons.
///
/// The taut tether bends at the polygon vertices *pushed back onto the obstacle* (a circle's n-gon
/// vertices moved out to radius `r`, a box's true corners), so every bend lies on the obstacle and a
/// chord between two bends on a circle dips into it by at most `sagitta`. With `depth ≥ 2·sagitta`
/// those chords stay outside the walking polygons, so a taut tether is itself a valid input path
/// (the taut tether of a taut tether is itself).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FreeSpaceConfig {
    /// Maximum depth of a taut chord inside a circle (the arc's chord error).
    pub sagitta: f64,
    /// How far inside each obstacle its walking polygon lies.
    pub depth: f64,
    /// The bounds are grown by this fraction of the scene size, so points on them count as inside.
    pub bounds_margin: f64,
}

impl Default for FreeSpaceConfig {
    fn default() -> Self {
        Self { sagitta: 4e-5, depth: 8.5e-5, bounds_margin: 1e-9 }
    }
}

/// How deep a path may dip into an obstacle and still be accepted: the tether model's own chord
/// tolerance (`FreeSpaceConfig::sagitta`, with a margin), so a taut tether is a valid path.
pub const PATH_TOLERANCE: f64 = 5e-5;

/// Exact orientation: > 0 when `a, b, c` turn counter-clockwise.
pub(crate) fn orient(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    orient2d(Coord { x: a.x, y: a.y }, Coord { x: b.x, y: b.y }, Coord { x: c.x, y: c.y })
}

/// The triangulated workspace of one scene. Build it once per scene and share it (`Arc`).
pub struct FreeSpace {
    cdt: ConstrainedDelaunayTriangulation<Point2<f64>>,
    /// Walking positions of the vertices (inside the obstacles).
    verts: Vec<Vec2>,
    /// Where a tether bending at each vertex is drawn (on the obstacle).
    verts_out: Vec<Vec2>,
    /// The obstacle each vertex was made from (`NONE` for the bounds and split vertices).
    vert_obstacle: Vec<u32>,
    /// Chord error allowed when drawing a tether (`FreeSpaceConfig::sagitta`).
    sagitta: f64,
    tris: Vec<[u32; 3]>,
    /// Neighbour across edge `i` (from vertex `i` to vertex `i+1`), or `NONE` on the hull.
    nbrs: Vec<[u32; 3]>,
    /// `NONE` for free triangles, else the obstacle index (or `OUTSIDE`).
    blocked: Vec<u32>,
    /// spade face index → triangle index.
    face_map: Vec<u32>,
    shapes: Vec<Shape>,
    centers: Vec<Vec2>,
}

impl std::fmt::Debug for FreeSpace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FreeSpace").field("vertices", &self.verts.len()).field("triangles", &self.tris.len()).finish()
    }
}

/// An obstacle's walking polygon (counter-clockwise) and, per vertex, where a tether bending there
/// is drawn (the vertex pushed back onto the obstacle).
fn polygon(shape: &Shape, cfg: &FreeSpaceConfig) -> (Vec<Vec2>, Vec<Vec2>) {
    match *shape {
        Shape::Circle { center, radius } => {
            let half_angle = (1.0 - (cfg.sagitta / radius).min(1.0)).acos();
            let n = ((std::f64::consts::PI / half_angle).ceil() as usize).max(8);
            let r_in = (radius - cfg.depth).max(radius * 0.5);
            let dirs = (0..n).map(|k| {
                let t = std::f64::consts::TAU * k as f64 / n as f64;
                Vec2::new(t.cos(), t.sin())
            });
            dirs.map(|d| (center + d * r_in, center + d * radius)).unzip()
        }
        Shape::Box { center, half_extents: h } => {
            let h_in = Vec2::new((h.x - cfg.depth).max(h.x * 0.5), (h.y - cfg.depth).max(h.y * 0.5));
            [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                .into_iter()
                .map(|(sx, sy)| (center + Vec2::new(sx * h_in.x, sy * h_in.y), center + Vec2::new(sx * h.x, sy * h.y)))
                .unzip()
        }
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

fn inside_convex(poly: &[Vec2], p: Vec2) -> bool {
    (0..poly.len()).all(|i| orient(poly[i], poly[(i + 1) % poly.len()], p) > 0.0)
}

impl FreeSpace {
    /// Triangulates the scene's free space with the default polygonisation.
    pub fn new(scene: &Scene) -> Result<Self, TopoError> {
        Self::with_config(scene, &FreeSpaceConfig::default())
    }

    /// Triangulates the scene's free space.
    pub fn with_config(scene: &Scene, cfg: &FreeSpaceConfig) -> Result<Self, TopoError> {
        let size = scene.bounds.size();
        let margin = cfg.bounds_margin * size.x.max(size.y);
        let tri_err = |e: spade::InsertionError| TopoError::Triangulation(e.to_string());
        let mut cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::new();
        let (lo, hi) = (scene.bounds.min - Vec2::new(margin, margin), scene.bounds.max + Vec2::new(margin, margin));
        let outer = vec![lo, Vec2::new(hi.x, lo.y), hi, Vec2::new(lo.x, hi.y)];
        let (polys, pushed): (Vec<Vec<Vec2>>, Vec<Vec<Vec2>>) =
            scene.obstacles.iter().map(|o| polygon(&o.shape, cfg)).unzip();
        let mut drawn = Vec::new();
        let rings = std::iter::once((NONE, (&outer, &outer)))
            .chain(polys.iter().zip(&pushed).enumerate().map(|(i, r)| (i as u32, r)));
        for (obstacle, (ring, out)) in rings {
            let handles = ring
                .iter()
                .map(|p| cdt.insert(Point2::new(p.x, p.y)).map_err(tri_err))
                .collect::<Result<Vec<_>, _>>()?;
            drawn.extend(handles.iter().zip(out).map(|(h, &o)| (h.index(), o, obstacle)));
            for i in 0..handles.len() {
                // Splitting keeps overlapping obstacles (and obstacles overhanging the bounds) valid.
                cdt.add_constraint_and_split(handles[i], handles[(i + 1) % handles.len()], |p| p);
            }
        }

        let mut verts = vec![Vec2::default(); cdt.num_vertices()];
        for v in cdt.vertices() {
            verts[v.fix().index()] = Vec2::new(v.position().x, v.position().y);
        }
        // Split vertices (where overlapping obstacles cross) are drawn where they are.
        let mut verts_out = verts.clone();
        let mut vert_obstacle = vec![NONE; verts.len()];
        for (i, o, obstacle) in drawn {
            verts_out[i] = o;
            vert_obstacle[i] = obstacle;
        }
        let mut face_map = vec![NONE; cdt.num_all_faces()];
        let mut tris = Vec::with_capacity(cdt.num_inner_faces());
        for (i, f) in cdt.inner_faces().enumerate() {
            face_map[f.fix().index()] = i as u32;
            tris.push(f.vertices().map(|v| v.fix().index() as u32));
        }
        let mut nbrs = vec![[NONE; 3]; tris.len()];
        let mut constrained = vec![[false; 3]; tris.len()];
        for f in cdt.inner_faces() {
            let t = face_map[f.fix().index()] as usize;
            for (k, e) in f.adjacent_edges().iter().enumerate() {
                nbrs[t][k] = e.rev().face().as_inner().map_or(NONE, |g| face_map[g.fix().index()]);
                constrained[t][k] = e.as_undirected().is_constraint_edge();
            }
        }

        // Regions bounded by constraint edges are uniformly free or blocked; classify each one by
        // the centroid of its largest triangle, which is robust against slivers.
        let area = |t: &[u32; 3]| orient(verts[t[0] as usize], verts[t[1] as usize], verts[t[2] as usize]);
        let mut blocked = vec![NONE; tris.len()];
        let mut region = vec![NONE; tris.len()];
        let mut stack = Vec::new();
        for seed in 0..tris.len() {
            if region[seed] != NONE {
                continue;
            }
            let mut members = Vec::new();
            region[seed] = seed as u32;
            stack.push(seed);
            while let Some(t) = stack.pop() {
                members.push(t);
                for k in 0..3 {
                    let n = nbrs[t][k];
                    if n != NONE && !constrained[t][k] && region[n as usize] == NONE {
                        region[n as usize] = seed as u32;
                        stack.push(n as usize);
                    }
                }
            }
            let big =
                members.iter().copied().max_by(|&a, &b| area(&tris[a]).total_cmp(&area(&tris[b]))).unwrap_or(seed);
            let c = tris[big].iter().fold(Vec2::default(), |s, &v| s + verts[v as usize]) * (1.0 / 3.0);
            let class = if !inside_convex(&outer, c) {
                OUTSIDE
            } else {
                polys.iter().position(|p| inside_convex(p, c)).map_or(NONE, |i| i as u32)
            };
            for t in members {
                blocked[t] = class;
            }
        }
        let shapes: Vec<Shape> = scene.obstacles.iter().map(|o| o.shape).collect();
        let centers = shapes.iter().map(Shape::center).collect();
        let sagitta = cfg.sagitta;
        Ok(Self { cdt, verts, verts_out, vert_obstacle, sagitta, tris, nbrs, blocked, face_map, shapes, centers })
    }

    /// Number of triangles (free and blocked).
    pub fn num_triangles(&self) -> usize {
        self.tris.len()
    }

    /// Number of triangulation vertices.
    pub fn num_vertices(&self) -> usize {
        self.verts.len()
    }

    /// Obstacle centres in scene order (the reference points of winding vectors).
    pub fn centers(&self) -> &[Vec2] {
        &self.centers
    }

    /// Position of vertex `v`.
    pub(crate) fn vertex(&self, v: u32) -> Vec2 {
        self.verts[v as usize]
    }

    /// Draws a taut tether: `anchor`, the bends at vertices `ids` pushed back onto their obstacles,
    /// `end`. Pushing the bends out moves them off the walking polygons' tangents, and a walking
    /// chord may pass between an obstacle's polygon and the obstacle itself, so (1) a drawn chord
    /// that dips into an obstacle by more than the sagitta is split at points on that obstacle,
    /// and (2) a bend that no longer turns around its obstacle is dropped. Both edits stay between
    /// the polygons and the obstacles, so the class is unchanged.
    pub(crate) fn draw_tether(&self, anchor: Vec2, ids: &[u32], end: Vec2, out: &mut Vec<Vec2>) {
        out.clear();
        let mut on = Vec::with_capacity(ids.len() + 2);
        self.push_bend(out, &mut on, anchor, NONE);
        let mut prev = NONE;
        for &v in ids {
            let obstacle = self.vert_obstacle[v as usize];
            // Chords between bends on one obstacle dip by the sagitta at most, by construction.
            if obstacle == NONE || obstacle != prev {
                self.push_clear(out, &mut on, self.verts_out[v as usize], obstacle, 0);
            } else {
                self.push_bend(out, &mut on, self.verts_out[v as usize], obstacle);
            }
            prev = obstacle;
        }
        self.push_clear(out, &mut on, end, NONE, 0);
    }

    /// Appends `b` (on obstacle `ob`), splitting the chord from the last point where it dips into
    /// an obstacle.
    fn push_clear(&self, out: &mut Vec<Vec2>, on: &mut Vec<u32>, b: Vec2, ob: u32, level: u32) {
        let a = out[out.len() - 1];
        if level < 32 {
            if let Some((m, om)) = self.deepest_dip(a, b) {
                self.push_clear(out, on, m, om, level + 1);
                self.push_clear(out, on, b, ob, level + 1);
                return;
            }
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
        let (lo, hi) = (Vec2::new(a.x.min(b.x), a.y.min(b.y)), Vec2::new(a.x.max(b.x), a.y.max(b.y)));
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

    /// Vertices of triangle `t`, counter-clockwise.
    pub(crate) fn triangle(&self, t: u32) -> [u32; 3] {
        self.tris[t as usize]
    }

    /// Whether `p` counts as strictly left of the directed edge `a→b`. A point exactly on the edge
    /// is assigned by a fixed rule per undirected edge (left of the lower-to-higher vertex id
    /// direction), so it belongs to exactly one of the two triangles sharing the edge.
    fn left_of(&self, a: u32, b: u32, p: Vec2) -> bool {
        let o = orient(self.vertex(a), self.vertex(b), p);
        if o != 0.0 { o > 0.0 } else { a < b }
    }

    fn blocked_obstacle(&self, t: u32) -> Option<Option<usize>> {
        match self.blocked[t as usize] {
            NONE => None,
            OUTSIDE => Some(None),
            i => Some(Some(i as usize)),
        }
    }

    /// The free triangle containing `p` (by the edge tie rule).
    pub fn locate(&self, p: Vec2) -> Result<u32, TopoError> {
        let blocked = |obstacle| TopoError::PointBlocked { point: p, obstacle };
        if !p.is_finite() {
            return Err(blocked(None));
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
        loop {
            let v = self.triangle(t);
            let out = [0, 1, 2].map(|i| !self.left_of(v[i], v[(i + 1) % 3], q));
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
            let n = self.nbrs[t as usize][exit];
            if n == NONE {
                return Err(TopoError::SegmentBlocked { segment, obstacle: None });
            }
            if let Some(obstacle) = self.blocked_obstacle(n) {
                return Err(TopoError::SegmentBlocked { segment, obstacle });
            }
            cross(t, n, exit);
            t = n;
        }
    }

    /// The exact homotopy key of a polyline: its reduced sleeve (see the module docs). Two paths
    /// with the same endpoints are homotopic in the free space iff their keys are equal.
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
