//! The free space of a scene as a constrained Delaunay triangulation, and walks of paths through it.
//!
//! Circles become inscribed regular polygons whose chords dip at most `sagitta` into the circle
//! (so every polygon vertex lies on the circle and no taut chord enters it by more than that),
//! boxes keep their corners, and every obstacle is shrunk by a tiny `shrink` so that a path that
//! grazes an obstacle (clearance exactly 0) never touches a triangulation vertex or a constraint
//! edge. All vertices then lie on obstacle or outer boundaries, so the dual graph of the free
//! triangles has exactly one independent cycle per hole: a path's sequence of crossed triangles
//! with immediate back-and-forth moves cancelled (the *sleeve*) is its exact homotopy class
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
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FreeSpaceConfig {
    /// Maximum depth of a circle polygon's chord inside the circle (≤ 1e-4 keeps taut tethers
    /// within the required tolerance).
    pub sagitta: f64,
    /// Obstacles are shrunk (and the bounds grown) by this fraction of the scene size.
    pub shrink: f64,
}

impl Default for FreeSpaceConfig {
    fn default() -> Self {
        Self { sagitta: 5e-5, shrink: 1e-7 }
    }
}

/// Exact orientation: > 0 when `a, b, c` turn counter-clockwise.
pub(crate) fn orient(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    orient2d(Coord { x: a.x, y: a.y }, Coord { x: b.x, y: b.y }, Coord { x: c.x, y: c.y })
}

/// The triangulated workspace of one scene. Build it once per scene and share it (`Arc`).
pub struct FreeSpace {
    cdt: ConstrainedDelaunayTriangulation<Point2<f64>>,
    verts: Vec<Vec2>,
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

/// Vertices of an obstacle's polygon, counter-clockwise.
fn polygon(shape: &Shape, cfg: &FreeSpaceConfig, shrink: f64) -> Vec<Vec2> {
    match *shape {
        Shape::Circle { center, radius } => {
            let r = (radius - shrink).max(radius * 0.5);
            let half_angle = (1.0 - (cfg.sagitta / r).min(1.0)).acos();
            let n = ((std::f64::consts::PI / half_angle).ceil() as usize).max(8);
            (0..n)
                .map(|k| {
                    let t = std::f64::consts::TAU * k as f64 / n as f64;
                    center + Vec2::new(t.cos(), t.sin()) * r
                })
                .collect()
        }
        Shape::Box { center, half_extents } => {
            let h = Vec2::new((half_extents.x - shrink).max(half_extents.x * 0.5), (half_extents.y - shrink).max(half_extents.y * 0.5));
            vec![center - h, center + Vec2::new(h.x, -h.y), center + h, center + Vec2::new(-h.x, h.y)]
        }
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
        let shrink = cfg.shrink * size.x.max(size.y);
        let tri_err = |e: spade::InsertionError| TopoError::Triangulation(e.to_string());
        let mut cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::new();
        let (lo, hi) = (scene.bounds.min - Vec2::new(shrink, shrink), scene.bounds.max + Vec2::new(shrink, shrink));
        let outer = [lo, Vec2::new(hi.x, lo.y), hi, Vec2::new(lo.x, hi.y)];
        let polys: Vec<Vec<Vec2>> = scene.obstacles.iter().map(|o| polygon(&o.shape, cfg, shrink)).collect();
        for ring in std::iter::once(&outer[..]).chain(polys.iter().map(|p| &p[..])) {
            let handles = ring
                .iter()
                .map(|p| cdt.insert(Point2::new(p.x, p.y)).map_err(tri_err))
                .collect::<Result<Vec<_>, _>>()?;
            for i in 0..handles.len() {
                // Splitting keeps overlapping obstacles (and obstacles overhanging the bounds) valid.
                cdt.add_constraint_and_split(handles[i], handles[(i + 1) % handles.len()], |p| p);
            }
        }

        let mut verts = vec![Vec2::default(); cdt.num_vertices()];
        for v in cdt.vertices() {
            verts[v.fix().index()] = Vec2::new(v.position().x, v.position().y);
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
            let big = members.iter().copied().max_by(|&a, &b| area(&tris[a]).total_cmp(&area(&tris[b]))).unwrap_or(seed);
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
        Ok(Self { cdt, verts, tris, nbrs, blocked, face_map, shapes, centers })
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
                let near = (0..self.shapes.len()).min_by(|&a, &b| {
                    self.shapes[a].sdf(q, 0.0).abs().total_cmp(&self.shapes[b].sdf(q, 0.0).abs())
                });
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
