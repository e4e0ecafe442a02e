//! The tangent graph of a disc robot's free space: the obstacles grown by the robot radius r have
//! only circular curved boundary pieces (a circle of radius R + r; a box's four corner circles of
//! radius r, its sides being the tangents between neighbouring corners), so shortest paths are
//! tangent segments joined by arcs (the visibility-graph argument of Lozano-Pérez & Wesley 1979,
//! for discs as in Liu & Arimoto's tangent graphs). A vertex is a tangent point with the direction
//! the path turns round its circle there; an arc may only continue in that direction.
//!
//! Built once per scene and radius: the bitangents between every pair of circles, each kept only
//! when it is collision-free (exact segment tests). A query adds the tangents from its start and
//! to its goal and links each circle's vertices into arcs, which are drawn as polygons of tangent
//! segments (on or outside the grown circle, so the robot's clearance holds on the drawn path).

use crate::PlanError;
use tmpd_geom::{Scene, Shape, Vec2};

/// Circles are grown by this much beyond R + r, so that float rounding leaves tangent segments
/// clear at exactly r (the exact segment tests compare with 0).
const MARGIN: f64 = 1e-9;

/// A circle of the grown boundary.
#[derive(Clone, Debug)]
struct Circle {
    c: Vec2,
    rho: f64,
    /// Obstacles an arc on this circle may come near (its own included).
    near: Vec<usize>,
}

/// A collision-free tangent segment between two circles, leaving `from` turning `o_from` (+1
/// counter-clockwise, −1 clockwise) and arriving on `to` turning `o_to`.
#[derive(Clone, Copy, Debug)]
struct Bitangent {
    from: usize,
    o_from: i8,
    p_from: Vec2,
    to: usize,
    o_to: i8,
    p_to: Vec2,
}

/// The scene's circles and collision-free bitangents at one robot radius.
#[derive(Clone, Debug)]
pub struct TangentGraph {
    scene: Scene,
    radius: f64,
    circles: Vec<Circle>,
    bitangents: Vec<Bitangent>,
}

/// One move of a query graph: to vertex `to`, drawn as `points` (the start excluded).
#[derive(Clone, Debug)]
pub(crate) struct Edge {
    pub to: usize,
    pub length: f64,
    pub points: Vec<Vec2>,
}

/// The graph of one query: vertex 0 is the start, vertex 1 the goal.
#[derive(Clone, Debug, Default)]
pub(crate) struct QueryGraph {
    pub points: Vec<Vec2>,
    pub edges: Vec<Vec<Edge>>,
}

/// The tangent from circle 1 (turning `o1`) to circle 2 (turning `o2`), as its two touching
/// points, if one exists (a zero radius makes a circle a point).
fn tangent(c1: Vec2, r1: f64, o1: i8, c2: Vec2, r2: f64, o2: i8) -> Option<(Vec2, Vec2)> {
    let delta = c2 - c1;
    let len = delta.norm();
    let k = f64::from(o2) * r2 - f64::from(o1) * r1;
    if len.is_nan() || len <= k.abs() + 1e-12 {
        return None;
    }
    let dh = delta * (1.0 / len);
    let perp = Vec2::new(-dh.y, dh.x);
    let cos = k / len;
    let sin = (1.0 - cos * cos).max(0.0).sqrt();
    // The left normal n of the direction d: the path touches circle i at c_i − o_i·r_i·n.
    [1.0, -1.0].into_iter().find_map(|sign| {
        let n = dh * cos + perp * (sin * sign);
        let d = Vec2::new(n.y, -n.x);
        let (p1, p2) = (c1 - n * (f64::from(o1) * r1), c2 - n * (f64::from(o2) * r2));
        ((p2 - p1).dot(d) > 1e-12).then_some((p1, p2))
    })
}

/// The angle of `p` round `c` in `[0, 2π)`.
fn angle(c: Vec2, p: Vec2) -> f64 {
    (p.y - c.y).atan2(p.x - c.x).rem_euclid(std::f64::consts::TAU)
}

impl TangentGraph {
    /// The graph of `scene` for a robot of radius `radius`.
    pub fn new(scene: &Scene, radius: f64) -> Result<Self, PlanError> {
        if !(radius.is_finite() && radius >= 0.0) {
            return Err(PlanError::InvalidRadius { radius });
        }
        let mut circles = Vec::new();
        for o in &scene.obstacles {
            match o.shape {
                Shape::Circle { center, radius: big } => circles.push((center, big + radius + MARGIN)),
                Shape::Box { center, half_extents: h } => {
                    for (sx, sy) in [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)] {
                        circles.push((center + Vec2::new(sx * h.x, sy * h.y), radius + MARGIN));
                    }
                }
            }
        }
        let circles: Vec<Circle> = circles
            .into_iter()
            .map(|(c, rho)| {
                let reach = rho + 2.0 * radius + 1e-6;
                let near = (scene.obstacles.iter().enumerate())
                    .filter(|(_, o)| o.shape.sdf(c, 0.0) < reach)
                    .map(|(i, _)| i)
                    .collect();
                Circle { c, rho, near }
            })
            .collect();
        let mut bitangents = Vec::new();
        for (i, a) in circles.iter().enumerate() {
            for (j, b) in circles.iter().enumerate() {
                if i == j {
                    continue;
                }
                for (o1, o2) in [(1, 1), (1, -1), (-1, 1), (-1, -1)] {
                    let Some((p, q)) = tangent(a.c, a.rho, o1, b.c, b.rho, o2) else { continue };
                    if scene.point_is_free(p, radius)
                        && scene.point_is_free(q, radius)
                        && scene.segment_is_free(p, q, radius)
                    {
                        bitangents.push(Bitangent { from: i, o_from: o1, p_from: p, to: j, o_to: o2, p_to: q });
                    }
                }
            }
        }
        Ok(Self { scene: scene.clone(), radius, circles, bitangents })
    }

    /// Whether this graph was built for `scene` at `radius`.
    pub fn is_for(&self, scene: &Scene, radius: f64) -> bool {
        self.radius == radius && &self.scene == scene
    }

    /// Collision-free bitangents kept.
    pub fn num_bitangents(&self) -> usize {
        self.bitangents.len()
    }

    /// The graph of a query from `start` to `goal` (both free at the graph's radius); `arc_step`
    /// is the largest angle one polygon piece of an arc may turn.
    pub(crate) fn query(&self, start: Vec2, goal: Vec2, arc_step: f64) -> QueryGraph {
        let (scene, r) = (&self.scene, self.radius);
        let mut g = QueryGraph { points: vec![start, goal], edges: vec![Vec::new(), Vec::new()] };
        // Per circle and direction: (angle, vertex) of every vertex on it.
        let mut on_circle: Vec<[Vec<(f64, usize)>; 2]> = vec![[Vec::new(), Vec::new()]; self.circles.len()];
        let slot = |o: i8| usize::from(o < 0);
        let add_vertex = |g: &mut QueryGraph, on: &mut Vec<[Vec<(f64, usize)>; 2]>, ci: usize, o: i8, p: Vec2| {
            let v = g.points.len();
            g.points.push(p);
            g.edges.push(Vec::new());
            on[ci][slot(o)].push((angle(self.circles[ci].c, p), v));
            v
        };
        let segment = |g: &mut QueryGraph, a: usize, b: usize| {
            let (p, q) = (g.points[a], g.points[b]);
            g.edges[a].push(Edge { to: b, length: p.dist(q), points: vec![q] });
        };
        if scene.segment_is_free(start, goal, r) {
            segment(&mut g, 0, 1);
        }
        for t in &self.bitangents {
            let a = add_vertex(&mut g, &mut on_circle, t.from, t.o_from, t.p_from);
            let b = add_vertex(&mut g, &mut on_circle, t.to, t.o_to, t.p_to);
            segment(&mut g, a, b);
        }
        for (ci, circle) in self.circles.iter().enumerate() {
            for o in [1i8, -1] {
                // From the start onto the circle; a start on the grown circle (at clearance
                // exactly r) joins it where it stands.
                let onto = tangent(start, 0.0, 1, circle.c, circle.rho, o).or_else(|| {
                    let d = start.dist(circle.c);
                    (d > 0.0 && d <= circle.rho).then(|| (start, circle.c + (start - circle.c) * (circle.rho / d)))
                });
                if let Some((_, q)) =
                    onto.filter(|&(_, q)| scene.point_is_free(q, r) && scene.segment_is_free(start, q, r))
                {
                    let b = add_vertex(&mut g, &mut on_circle, ci, o, q);
                    segment(&mut g, 0, b);
                }
                let off = tangent(circle.c, circle.rho, o, goal, 0.0, 1).or_else(|| {
                    let d = goal.dist(circle.c);
                    (d > 0.0 && d <= circle.rho).then(|| (circle.c + (goal - circle.c) * (circle.rho / d), goal))
                });
                if let Some((p, _)) =
                    off.filter(|&(p, _)| scene.point_is_free(p, r) && scene.segment_is_free(p, goal, r))
                {
                    let a = add_vertex(&mut g, &mut on_circle, ci, o, p);
                    segment(&mut g, a, 1);
                }
            }
        }
        // Arcs: each vertex to the next one round its circle in its direction.
        for (ci, circle) in self.circles.iter().enumerate() {
            for o in [1i8, -1] {
                let list = &mut on_circle[ci][slot(o)];
                list.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                let n = list.len();
                if n < 2 {
                    continue;
                }
                for k in 0..n {
                    let (from, to) =
                        if o > 0 { (list[k], list[(k + 1) % n]) } else { (list[k], list[(k + n - 1) % n]) };
                    let sweep = (f64::from(o) * (to.0 - from.0)).rem_euclid(std::f64::consts::TAU);
                    if let Some((length, points)) = self.arc(circle, from.0, o, sweep, g.points[to.1], arc_step) {
                        g.edges[from.1].push(Edge { to: to.1, length, points });
                    }
                }
            }
        }
        g
    }

    /// The polygon of tangent segments that replaces an arc of `circle` from angle `a` turning
    /// `sweep` in direction `o` and ending at `end`, with its length; `None` where it collides.
    fn arc(&self, circle: &Circle, a: f64, o: i8, sweep: f64, end: Vec2, step: f64) -> Option<(f64, Vec<Vec2>)> {
        let start = circle.c + Vec2::new(a.cos(), a.sin()) * circle.rho;
        if sweep <= 0.0 {
            return Some((0.0, vec![end]));
        }
        let n = (sweep / step).ceil().max(1.0) as usize;
        let delta = sweep / n as f64;
        // The tangents at the ends of each piece meet at its middle angle, 1/cos(δ/2) out.
        let out = circle.rho / (delta / 2.0).cos();
        let mut points: Vec<Vec2> = (0..n)
            .map(|k| a + f64::from(o) * (k as f64 + 0.5) * delta)
            .map(|t| circle.c + Vec2::new(t.cos(), t.sin()) * out)
            .collect();
        points.push(end);
        let (scene, r) = (&self.scene, self.radius);
        let mut prev = start;
        for &p in &points {
            let clear = scene.bounds.contains(p, r)
                && circle.near.iter().all(|&i| scene.obstacles[i].shape.segment_sdf(prev, p, r) >= 0.0);
            if !clear {
                return None;
            }
            prev = p;
        }
        let length = std::iter::once(start).chain(points.iter().copied()).collect::<Vec<_>>();
        Some((tmpd_geom::polyline_length(&length), points))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tangents_touch_both_circles_at_right_angles() {
        let (c1, c2) = (Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.3));
        for (o1, o2) in [(1, 1), (1, -1), (-1, 1), (-1, -1)] {
            let (p, q) = tangent(c1, 0.2, o1, c2, 0.1, o2).unwrap();
            assert!((p.dist(c1) - 0.2).abs() < 1e-12 && (q.dist(c2) - 0.1).abs() < 1e-12);
            let d = q - p;
            assert!(d.dot(p - c1).abs() < 1e-12 && d.dot(q - c2).abs() < 1e-12, "tangent at both ends");
            // The path turns round circle 1 in direction o1 where it leaves it.
            assert_eq!((p - c1).cross(d).signum() as i8, o1);
            assert_eq!((q - c2).cross(d).signum() as i8, o2);
        }
        assert!(tangent(c1, 0.5, 1, Vec2::new(0.1, 0.0), 0.0, 1).is_none(), "a point inside has none");
    }
}
