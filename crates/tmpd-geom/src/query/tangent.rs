//! Tangents from a point to a shape, and whether a convex polygon meets a shape: what following a
//! taut tether's last piece as it turns about its contact takes.

use crate::{Shape, Vec2};

impl Shape {
    /// The point where a line from `x` touches the shape with the shape on its `side` (`side > 0`:
    /// on the left of the line's direction from the touching point to `x`, so a tether coming
    /// round the shape counter-clockwise leaves it there for `x`); `None` where `x` is inside. On
    /// a box, the corner where the line touches (either one, where it runs along a side).
    pub fn tangent_from(&self, x: Vec2, side: f64) -> Option<Vec2> {
        match *self {
            Shape::Circle { center, radius } => {
                let v = x - center;
                let d2 = v.norm2();
                // Inside, on the circle, or NaN: no tangent.
                if d2.partial_cmp(&(radius * radius)) != Some(std::cmp::Ordering::Greater) {
                    return None;
                }
                // At the angle acos(r / d) from `v`: r (v r − v⊥ side √(d² − r²)) / d², one root and one
                // division (following a tether takes one a move).
                let n = Vec2::new(-v.y, v.x);
                Some(center + (v * radius - n * (side.signum() * (d2 - radius * radius).sqrt())) * (radius / d2))
            }
            Shape::Box { center, half_extents: h } => {
                if (x.x - center.x).abs() <= h.x && (x.y - center.y).abs() <= h.y {
                    return None;
                }
                let corners = box_corners(center, h);
                // The corner that leaves the others on `side` of the line from it to `x`.
                corners.into_iter().find(|&t| corners.iter().all(|&p| side * (x - t).cross(p - t) >= 0.0))
            }
        }
    }

    /// Whether the shape grown by `inflate` meets the convex polygon `poly` (its vertices in
    /// either turning order; a point or a segment where they are collinear): an edge of the
    /// polygon comes within `inflate` of the shape, or the shape's centre lies inside it (exact
    /// segment distances, so no shape is missed; a box's grown corners count as round).
    pub fn meets_convex(&self, poly: &[Vec2], inflate: f64) -> bool {
        let n = poly.len();
        if n == 0 {
            return false;
        }
        let near = (0..n).any(|i| self.segment_sdf(poly[i], poly[(i + 1) % n], inflate) <= 0.0);
        near || contains_convex(poly, self.center())
    }
}

/// The line that touches `a` and then `b` (going from `a` to `b`) with `a` on its side `side_a`
/// and `b`, grown by `grow_b`, on its side `side_b` ([`Shape::tangent_from`]'s sides): the points
/// where it touches them, `None` where there is none (the shapes too close). A circle of radius 0
/// stands for a point. On a box, it touches a corner (grown: the corner's disc).
pub fn bitangent(a: &Shape, side_a: f64, b: &Shape, side_b: f64, grow_b: f64) -> Option<(Vec2, Vec2)> {
    // Each shape as discs it is the hull of: a circle itself, a box its corners.
    let discs = |s: &Shape, grow: f64| -> ([(Vec2, f64); 4], usize) {
        match *s {
            Shape::Circle { center, radius } => ([(center, radius + grow); 4], 1),
            Shape::Box { center, half_extents } => (box_corners(center, half_extents).map(|c| (c, grow)), 4),
        }
    };
    let ((da, na), (db, nb)) = (discs(a, 0.0), discs(b, grow_b));
    // On its side: every disc of a shape at least its radius from the line, on the side wanted.
    let beside = |discs: &[(Vec2, f64)], side: f64, t: Vec2, n: Vec2| {
        discs.iter().all(|&(c, r)| side * n.dot(c - t) >= r - 1e-12)
    };
    for &(c1, r1) in &da[..na] {
        for &(c2, r2) in &db[..nb] {
            // The line's left normal n: n·(c − t) = side·r for both discs, going from 1 to 2.
            let e = c2 - c1;
            let dist = e.norm();
            let k = (side_b * r2 - side_a * r1) / dist;
            if !(dist > 0.0 && k.abs() < 1.0) {
                continue;
            }
            let (e, q) = (e * (1.0 / dist), (1.0 - k * k).sqrt());
            let n = e * k + Vec2::new(-e.y, e.x) * q;
            let (t1, t2) = (c1 - n * (side_a * r1), c2 - n * (side_b * r2));
            if beside(&da[..na], side_a, t1, n) && beside(&db[..nb], side_b, t2, n) {
                return Some((t1, t2));
            }
        }
    }
    None
}

/// A box's corners, counter-clockwise.
fn box_corners(center: Vec2, h: Vec2) -> [Vec2; 4] {
    [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(sx, sy)| center + Vec2::new(sx * h.x, sy * h.y))
}

/// Whether `p` lies inside the convex polygon `poly` (either turning order; on an edge counts).
fn contains_convex(poly: &[Vec2], p: Vec2) -> bool {
    let n = poly.len();
    let (mut pos, mut neg) = (false, false);
    for i in 0..n {
        let c = (poly[(i + 1) % n] - poly[i]).cross(p - poly[i]);
        pos |= c > 0.0;
        neg |= c < 0.0;
    }
    n >= 3 && !(pos && neg)
}

/// The convex hull of at most eight points: a polygon counter-clockwise, collinear points dropped
/// (fewer than three vertices where the points are collinear), kept on the stack.
#[derive(Clone, Copy, Debug)]
pub struct SmallHull {
    pts: [Vec2; 8],
    n: usize,
}

impl SmallHull {
    /// The hull of `points` (at most eight: panics on more).
    pub fn of(points: &[Vec2]) -> Self {
        assert!(points.len() <= 8, "a small hull of {} points", points.len());
        let mut sorted = [Vec2::default(); 8];
        let k = points.len();
        sorted[..k].copy_from_slice(points);
        let sorted = &mut sorted[..k];
        sorted.sort_unstable_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
        // The chain holds at most one point more than it was given.
        let mut out = [Vec2::default(); 9];
        let mut n = 0;
        // Andrew's monotone chain: the lower hull left to right, then the upper right to left.
        let left = |out: &[Vec2], n: usize, p: Vec2| (out[n - 1] - out[n - 2]).cross(p - out[n - 2]) > 0.0;
        for &p in sorted.iter() {
            while n >= 2 && !left(&out, n, p) {
                n -= 1;
            }
            if n == 0 || out[n - 1] != p {
                out[n] = p;
                n += 1;
            }
        }
        let lower = n + 1;
        for &p in sorted.iter().rev().skip(1) {
            while n >= lower && !left(&out, n, p) {
                n -= 1;
            }
            out[n] = p;
            n += 1;
        }
        // The chain ends where it began (where there was more than one point).
        if n > 1 && out[n - 1] == out[0] {
            n -= 1;
        }
        let mut pts = [Vec2::default(); 8];
        pts[..n].copy_from_slice(&out[..n]);
        Self { pts, n }
    }

    /// The vertices, counter-clockwise.
    pub fn points(&self) -> &[Vec2] {
        &self.pts[..self.n]
    }
}

/// The shapes other than `except` that, grown by `inflate`, meet the convex polygon `poly`
/// (counter-clockwise): boxes and the polygon's edge lines weed out the shapes far from it,
/// [`Shape::meets_convex`] decides the rest.
pub fn convex_meeting<'a>(
    shapes: &'a [Shape],
    poly: &'a [Vec2],
    inflate: f64,
    except: Option<usize>,
) -> impl Iterator<Item = usize> + 'a {
    let first = poly.first().copied().unwrap_or_default();
    let (lo, hi) = poly.iter().fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    let n = poly.len();
    shapes.iter().enumerate().filter_map(move |(i, shape)| {
        let (a, b) = shape.aabb();
        let g = inflate;
        if n == 0 || Some(i) == except || a.x - g > hi.x || b.x + g < lo.x || a.y - g > hi.y || b.y + g < lo.y {
            return None;
        }
        // Outside an edge's line by more than the shape's bounding radius: apart.
        let (c, reach) = (shape.center(), (b - a).norm() * 0.5 + inflate);
        let apart = n >= 2
            && (0..n).any(|k| {
                let e = poly[(k + 1) % n] - poly[k];
                e.cross(c - poly[k]) < -reach * e.norm()
            });
        (!apart && shape.meets_convex(poly, inflate)).then_some(i)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec2, b: Vec2) -> bool {
        a.dist(b) < 1e-12
    }

    #[test]
    fn a_tangent_touches_the_shape_with_the_shape_on_its_side() {
        let circle = Shape::Circle { center: Vec2::new(0.0, 0.0), radius: 1.0 };
        let x = Vec2::new(2.0, 0.0);
        // From (2, 0) the tangents touch at 60° above and below the x axis.
        let (c, s) = (0.5, 3f64.sqrt() / 2.0);
        let up = circle.tangent_from(x, 1.0).unwrap();
        let down = circle.tangent_from(x, -1.0).unwrap();
        assert!(close(up, Vec2::new(c, s)) || close(down, Vec2::new(c, s)));
        assert!((x - up).cross(circle.center() - up) > 0.0, "left: the centre on the left of t → x");
        assert!((x - down).cross(circle.center() - down) < 0.0);
        assert!(close(up, Vec2::new(c, -s)), "{up:?}");
        assert_eq!(circle.tangent_from(Vec2::new(0.5, 0.0), 1.0), None);

        let b = Shape::Box { center: Vec2::new(0.0, 0.0), half_extents: Vec2::new(1.0, 0.5) };
        let x = Vec2::new(3.0, 2.0);
        for side in [1.0, -1.0] {
            let t = b.tangent_from(x, side).unwrap();
            let corners = box_corners(b.center(), Vec2::new(1.0, 0.5));
            assert!(corners.iter().all(|&p| side * (x - t).cross(p - t) >= 0.0));
        }
        assert!(close(b.tangent_from(x, 1.0).unwrap(), Vec2::new(1.0, -0.5)));
        assert!(close(b.tangent_from(x, -1.0).unwrap(), Vec2::new(-1.0, 0.5)));
        assert_eq!(b.tangent_from(Vec2::new(0.5, 0.0), 1.0), None);
    }

    #[test]
    fn a_bitangent_touches_both_shapes_with_each_on_its_side() {
        let a = Shape::Circle { center: Vec2::new(0.0, 0.0), radius: 1.0 };
        let b = Shape::Circle { center: Vec2::new(4.0, 0.0), radius: 0.5 };
        let bx = Shape::Box { center: Vec2::new(4.0, 0.0), half_extents: Vec2::new(0.5, 0.3) };
        let point = Shape::Circle { center: Vec2::new(-3.0, 0.2), radius: 0.0 };
        for (p, q) in [(a, b), (a, bx), (point, b), (bx, a), (point, bx)] {
            for (sa, sb) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                let (t1, t2) = bitangent(&p, sa, &q, sb, 0.0).unwrap();
                let d = t2 - t1;
                // Both touch (within rounding) and each lies on its side of the line.
                assert!(p.sdf(t1, 0.0).abs() < 1e-9 && q.sdf(t2, 0.0).abs() < 1e-9, "{t1:?} {t2:?}");
                // Every point of each shape (a grid over its box) lies on its side of the line.
                let beside = |s: &Shape, side: f64, t: Vec2| {
                    let (lo, hi) = s.aabb();
                    (0..=20).all(|i| {
                        (0..=20).all(|j| {
                            let x = lo + Vec2::new((hi.x - lo.x) * i as f64, (hi.y - lo.y) * j as f64) * 0.05;
                            s.sdf(x, 0.0) > 0.0 || side * d.cross(x - t) >= -1e-9
                        })
                    })
                };
                assert!(beside(&p, sa, t1) && beside(&q, sb, t2), "{sa} {sb}: a shape crosses the line");
                // Grown, the line moves off the shape by the growth.
                let (_, g2) = bitangent(&p, sa, &q, sb, 0.1).unwrap();
                assert!((q.sdf(g2, 0.0) - 0.1).abs() < 1e-9, "{g2:?}");
            }
        }
        assert_eq!(bitangent(&a, 1.0, &Shape::Circle { center: Vec2::new(0.5, 0.0), radius: 0.2 }, 1.0, 0.0), None);
    }

    #[test]
    fn a_convex_polygon_meets_what_it_overlaps_or_surrounds_and_nothing_else() {
        let tri = [Vec2::new(0.0, 0.0), Vec2::new(4.0, 0.0), Vec2::new(0.0, 4.0)];
        assert!(Shape::Circle { center: Vec2::new(1.0, 1.0), radius: 0.1 }.meets_convex(&tri, 0.0), "inside");
        assert!(Shape::Circle { center: Vec2::new(2.0, -0.5), radius: 0.6 }.meets_convex(&tri, 0.0), "across an edge");
        assert!(!Shape::Circle { center: Vec2::new(3.0, 3.0), radius: 0.6 }.meets_convex(&tri, 0.0));
        assert!(
            Shape::Circle { center: Vec2::new(3.0, 3.0), radius: 0.6 }.meets_convex(&tri, 0.85),
            "within the inflation"
        );
        assert!(Shape::Box { center: Vec2::new(-1.0, 2.0), half_extents: Vec2::new(1.1, 0.2) }.meets_convex(&tri, 0.0));
        assert!(
            !Shape::Box { center: Vec2::new(-1.0, 2.0), half_extents: Vec2::new(0.9, 0.2) }.meets_convex(&tri, 0.0)
        );
        let hull = SmallHull::of(&[tri[0], Vec2::new(1.0, 1.0), tri[1], tri[2], tri[1]]);
        assert_eq!(hull.points(), &[tri[0], tri[1], tri[2]]);
        assert!(
            contains_convex(hull.points(), Vec2::new(1.0, 1.0)) && !contains_convex(hull.points(), Vec2::new(3.0, 3.0))
        );
        assert_eq!(SmallHull::of(&[tri[0], tri[1], Vec2::new(2.0, 0.0)]).points(), &[tri[0], tri[1]]);
        // The shapes' test agrees with the shapes' own, and leaves out the one excepted.
        let shapes = [
            Shape::Circle { center: Vec2::new(1.0, 1.0), radius: 0.1 },
            Shape::Circle { center: Vec2::new(3.0, 3.0), radius: 0.6 },
            Shape::Box { center: Vec2::new(-1.0, 2.0), half_extents: Vec2::new(0.9, 0.2) },
        ];
        let meeting = |grow, except| convex_meeting(&shapes, hull.points(), grow, except).collect::<Vec<_>>();
        assert_eq!(meeting(0.0, None), vec![0]);
        assert_eq!(meeting(0.0, Some(0)), Vec::<usize>::new());
        assert_eq!(meeting(0.85, Some(0)), vec![1, 2]);
    }
}
