//! The free space of a scene as a constrained Delaunay triangulation.
//!
//! Each obstacle becomes a convex polygon slightly *inside* it (`polygon`): a circle of radius
//! `r` an n-gon of radius `r − depth`, a box its corners pulled in by `depth`. A path that touches
//! an obstacle (clearance 0, or dipping in by less than `depth`) therefore never meets a
//! triangulation vertex or a constraint edge, so walks are never degenerate. All vertices lie on
//! the polygons or the outer ring, so the dual graph of the free triangles has one independent
//! cycle per hole: a path's sequence of crossed triangles with immediate back-and-forth moves
//! cancelled (the *sleeve*, `walk`) is its exact homotopy class, and the funnel algorithm over that
//! sleeve gives the shortest path of the class (Hershberger & Snoeyink, "Computing minimum length
//! paths of a given homotopy class", 1994); `drawing` puts that path's bends back onto the
//! obstacles.
//!
//! This file holds the triangulation itself: inserting the polygons as constraints and telling
//! free triangles from blocked ones.

mod drawing;
mod polygon;
mod walk;

pub(crate) use drawing::{Drawn, bend_angle};
pub use polygon::{FreeSpaceConfig, PATH_TOLERANCE};
pub use walk::HomotopyKey;
pub(crate) use walk::reduce_push;

use crate::TopoError;
use crate::contacts::Discs;
use crate::winding::CutOrder;
use polygon::{bounds_ring, inside_convex};
use robust::{Coord, orient2d};
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};
use tmpd_geom::{Scene, Shape, Vec2};

/// No triangle / free triangle marker.
const NONE: u32 = u32::MAX;
/// `blocked` value of triangles outside the bounds.
const OUTSIDE: u32 = u32::MAX - 1;

/// Exact orientation: > 0 when `a, b, c` turn counter-clockwise.
pub(crate) fn orient(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    orient2d(Coord { x: a.x, y: a.y }, Coord { x: b.x, y: b.y }, Coord { x: c.x, y: c.y })
}

/// A triangle and what the crossing walk reads of it, together: a walk step then reads one
/// record (two to a cache line) instead of one in each of three arrays.
#[derive(Clone, Copy, Debug)]
struct Cell {
    /// Vertices, counter-clockwise.
    verts: [u32; 3],
    /// Neighbour across edge `i` (from vertex `i` to vertex `i+1`), or `NONE` on the hull.
    nbrs: [u32; 3],
    /// `NONE` for free triangles, else the obstacle index (or `OUTSIDE`).
    blocked: u32,
    /// Per edge, the neighbour's edge back to this triangle (3 on the hull).
    back: [u8; 3],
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
    /// The triangles, each with what a walk reads of it in one record.
    cells: Vec<Cell>,
    /// spade face index → triangle index.
    face_map: Vec<u32>,
    shapes: Vec<Shape>,
    centers: Vec<Vec2>,
    /// The centres in the order a winding sweep visits them (`TetherState::extend`).
    cuts: CutOrder,
    /// The obstacles as a followed tether's piece tests them ([`crate::ContactStacks`]).
    discs: Discs,
}

impl std::fmt::Debug for FreeSpace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FreeSpace").field("vertices", &self.verts.len()).field("triangles", &self.cells.len()).finish()
    }
}

impl FreeSpace {
    /// Triangulates the scene's free space with the default polygonisation.
    pub fn new(scene: &Scene) -> Result<Self, TopoError> {
        Self::with_config(scene, &FreeSpaceConfig::default())
    }

    /// Triangulates the scene's free space.
    pub fn with_config(scene: &Scene, cfg: &FreeSpaceConfig) -> Result<Self, TopoError> {
        cfg.validate()?;
        let outer = bounds_ring(&scene.bounds, cfg)?;
        let (polys, pushed): (Vec<Vec<Vec2>>, Vec<Vec<Vec2>>) = scene
            .obstacles
            .iter()
            .enumerate()
            .map(|(i, o)| polygon::polygon(&o.shape, cfg, i))
            .collect::<Result<Vec<_>, _>>()?
            .into_iter()
            .unzip();

        let mut cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::new();
        let mut drawn = Vec::new();
        let rings = std::iter::once((None, (&outer, &outer)))
            .chain(polys.iter().zip(&pushed).enumerate().map(|(i, r)| (Some(i), r)));
        for (obstacle, (ring, out)) in rings {
            let handles = ring
                .iter()
                .map(|&point| {
                    cdt.insert(Point2::new(point.x, point.y))
                        .map_err(|_| TopoError::CoordinateOutOfRange { point, obstacle })
                })
                .collect::<Result<Vec<_>, _>>()?;
            let tag = obstacle.map_or(NONE, |i| i as u32);
            drawn.extend(handles.iter().zip(out).map(|(h, &o)| (h.index(), o, tag)));
            for edge in 0..handles.len() {
                let (from, to) = (handles[edge], handles[(edge + 1) % handles.len()]);
                // Splitting keeps overlapping obstacles (and obstacles overhanging the bounds) valid.
                if cdt.add_constraint_and_split(from, to, |p| p).is_empty() && from != to {
                    return Err(TopoError::ConstraintRefused { edge, obstacle });
                }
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
        let centers: Vec<Vec2> = shapes.iter().map(Shape::center).collect();
        let cuts = CutOrder::new(&centers);
        let sagitta = cfg.sagitta;
        let cells = (0..tris.len())
            .map(|t| {
                // `NONE` indexes past the end: no neighbour, no edge back.
                let back = nbrs[t].map(|n| {
                    let edge = nbrs.get(n as usize).and_then(|m| m.iter().position(|&e| e as usize == t));
                    edge.map_or(3, |k| k as u8)
                });
                Cell { verts: tris[t], nbrs: nbrs[t], blocked: blocked[t], back }
            })
            .collect();
        let discs = Discs::new(&shapes);
        Ok(Self { cdt, verts, verts_out, vert_obstacle, sagitta, cells, face_map, shapes, centers, cuts, discs })
    }

    /// Number of triangles (free and blocked).
    pub fn num_triangles(&self) -> usize {
        self.cells.len()
    }

    /// Number of triangulation vertices.
    pub fn num_vertices(&self) -> usize {
        self.verts.len()
    }

    /// The chord error its tethers are drawn with (`FreeSpaceConfig::sagitta`).
    pub fn sagitta(&self) -> f64 {
        self.sagitta
    }

    /// The obstacles' shapes in scene order.
    pub fn shapes(&self) -> &[Shape] {
        &self.shapes
    }

    /// Obstacle centres in scene order (the reference points of winding vectors).
    pub fn centers(&self) -> &[Vec2] {
        &self.centers
    }

    /// The obstacles' discs for following a tether's contacts.
    pub(crate) fn discs(&self) -> &Discs {
        &self.discs
    }

    /// The centres' order for winding sweeps.
    pub(crate) fn cuts(&self) -> &CutOrder {
        &self.cuts
    }

    /// Position of vertex `v`.
    pub(crate) fn vertex(&self, v: u32) -> Vec2 {
        self.verts[v as usize]
    }

    /// Vertices of triangle `t`, counter-clockwise.
    pub(crate) fn triangle(&self, t: u32) -> [u32; 3] {
        self.cells[t as usize].verts
    }

    /// The obstacle blocking triangle `t` (`Some(None)`: outside the bounds), `None` when free.
    fn blocked_obstacle(&self, t: u32) -> Option<Option<usize>> {
        match self.cells[t as usize].blocked {
            NONE => None,
            OUTSIDE => Some(None),
            i => Some(Some(i as usize)),
        }
    }
}
