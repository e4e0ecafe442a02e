//! Cable–obstacle contacts: the obstacles near a segment and the closest point of a segment.

use tmpd_geom::query::closest_param;
use tmpd_geom::{ObstacleGrid, Scene, Shape, Vec2};

/// The obstacles near a cable segment: a segment no longer than `max_segment` whose midpoint
/// lies in a grid cell can only come within `contact + drift` of the obstacles listed there (the
/// grid's reach is half the segment plus that). Longer segments (a cable pulled hard) are checked
/// against every obstacle.
///
/// The constraint passes of a substep ask for the same segments' neighbours many times, so each
/// segment also keeps the obstacles within `contact + drift` of it as the cable lay at the last
/// [`NearObstacles::refresh_if_moved`]: while neither of its particles has moved more than
/// `drift` since, every point of the segment has moved at most `drift`, so an obstacle not in
/// that list is farther than `contact` from it. The lists are the grid's, filtered, so ascending as well:
/// whoever loops over them does the same float operations in the same order as over the grid.
#[derive(Clone)]
pub(crate) struct NearObstacles {
    shapes: Vec<Shape>,
    /// Each shape's bounding box.
    boxes: Vec<(Vec2, Vec2)>,
    /// Every obstacle index (for long segments).
    all: Vec<u32>,
    max_segment: f64,
    grid: ObstacleGrid,
    contact: f64,
    drift: f64,
    /// The particles at the last refresh, and segment `i`'s obstacles then:
    /// `ids[starts[i]..starts[i + 1]]`.
    reference: Vec<Vec2>,
    starts: Vec<u32>,
    ids: Vec<u32>,
    /// Whether each particle has moved more than `drift` since the refresh, as of the last
    /// [`NearObstacles::track`] or [`NearObstacles::moved`].
    out: Vec<bool>,
}

impl NearObstacles {
    /// `contact`: the distance within which obstacles matter; `drift`: how far particles may move
    /// between refreshes before a segment falls back on the grid.
    pub(crate) fn new(scene: &Scene, max_segment: f64, contact: f64, drift: f64) -> Self {
        let reach = 0.5 * max_segment + contact + drift;
        let shapes: Vec<Shape> = scene.obstacles.iter().map(|o| o.shape).collect();
        Self {
            all: (0..shapes.len() as u32).collect(),
            boxes: shapes.iter().map(|s| s.aabb()).collect(),
            shapes,
            max_segment,
            grid: ObstacleGrid::new(scene, reach, 64, reach),
            contact,
            drift,
            reference: Vec::new(),
            starts: Vec::new(),
            ids: Vec::new(),
            out: Vec::new(),
        }
    }

    /// The obstacle `k` (an index these lists give).
    pub(crate) fn shape(&self, k: u32) -> &Shape {
        &self.shapes[k as usize]
    }

    /// Whether obstacle `k` is surely farther than `dist` from every point of the box `lo`–`hi`
    /// (a point, or a segment's bounding box): their bounding boxes are more than `dist` apart
    /// along an axis (by a margin far above rounding). A quick, exact skip: an obstacle it passes
    /// is one the exact distance would find beyond `dist` too.
    pub(crate) fn beyond(&self, k: u32, lo: Vec2, hi: Vec2, dist: f64) -> bool {
        let (blo, bhi) = self.boxes[k as usize];
        let gap = dist + 1e-9;
        lo.x > bhi.x + gap || lo.y > bhi.y + gap || blo.x > hi.x + gap || blo.y > hi.y + gap
    }

    /// The grid's obstacles that may come within `contact + drift` of the segment `a`–`b`.
    fn grid_near(&self, a: Vec2, b: Vec2) -> &[u32] {
        if (b - a).norm2() > self.max_segment * self.max_segment { &self.all } else { self.grid.near(a.lerp(b, 0.5)) }
    }

    /// The obstacles that may come within `contact` of segment `i`, now from `a` (particle `i`) to
    /// `b` (particle `i + 1`), ascending.
    pub(crate) fn near(&self, i: usize, a: Vec2, b: Vec2) -> &[u32] {
        let close =
            |p: Vec2, j: usize| self.reference.get(j).is_some_and(|&r| (p - r).norm2() <= self.drift * self.drift);
        if close(a, i) && close(b, i + 1) {
            &self.ids[self.starts[i] as usize..self.starts[i + 1] as usize]
        } else {
            self.grid_near(a, b)
        }
    }

    /// Lists each segment's obstacles anew if some particle of `x` has moved more than half the
    /// drift since the last refresh (so the substep's own moves seldom exceed the rest).
    #[inline(never)] // see Cable::substep_to
    pub(crate) fn refresh_if_moved(&mut self, x: &[Vec2]) {
        let half = 0.25 * self.drift * self.drift;
        if self.reference.len() == x.len() && x.iter().zip(&self.reference).all(|(p, r)| (*p - *r).norm2() <= half) {
            return;
        }
        let (mut starts, mut ids) = (std::mem::take(&mut self.starts), std::mem::take(&mut self.ids));
        starts.clear();
        ids.clear();
        starts.push(0);
        let within = self.contact + self.drift;
        for w in x.windows(2) {
            ids.extend(
                self.grid_near(w[0], w[1])
                    .iter()
                    .filter(|&&k| closest_within(self.shape(k), w[0], w[1], within).is_some_and(|c| c.1 <= within)),
            );
            starts.push(ids.len() as u32);
        }
        (self.starts, self.ids) = (starts, ids);
        self.reference.clear();
        self.reference.extend_from_slice(x);
        self.out.clear();
        self.out.resize(x.len(), false);
    }

    /// Notes, for every particle of `x`, whether it has moved more than `drift` since the refresh.
    #[inline(never)] // see Cable::substep_to
    pub(crate) fn track(&mut self, x: &[Vec2]) {
        let d2 = self.drift * self.drift;
        for ((o, p), r) in self.out.iter_mut().zip(x).zip(&self.reference) {
            *o = (*p - *r).norm2() > d2;
        }
    }

    /// Notes where particle `i` has moved to (after [`NearObstacles::track`]).
    pub(crate) fn moved(&mut self, i: usize, p: Vec2) {
        self.out[i] = (p - self.reference[i]).norm2() > self.drift * self.drift;
    }

    /// Whether no obstacle comes within `contact` of segment `i`, going by the last
    /// [`NearObstacles::track`] and [`NearObstacles::moved`]: a quick skip for the passes, which
    /// keep those notes current.
    pub(crate) fn quiet(&self, i: usize) -> bool {
        self.starts[i] == self.starts[i + 1] && !self.out[i] && !self.out[i + 1]
    }
}

/// Whether `p` is surely farther than `dist` (≥ 0) from `shape`: for a circle, decided on
/// squared distances with a margin far above rounding (so only where the exact distance finds it
/// beyond `dist` too), without the square root; never for a box.
#[inline]
pub(crate) fn surely_beyond(shape: &Shape, p: Vec2, dist: f64) -> bool {
    match *shape {
        Shape::Circle { center, radius } => {
            let r = (radius + dist) * (1.0 + 1e-9) + 1e-12;
            (p - center).norm2() > r * r
        }
        Shape::Box { .. } => false,
    }
}

/// [`closest_on_segment`], or `None` where a circle's closest point is [`surely_beyond`] `dist`
/// (the contacts' quick skip: about half the circles they test push nothing).
#[inline]
pub(crate) fn closest_within(shape: &Shape, a: Vec2, b: Vec2, dist: f64) -> Option<(f64, f64, Vec2)> {
    let at = |t: f64| {
        let (d, n) = shape.sdf_grad(a.lerp(b, t), 0.0);
        (t, d, n)
    };
    match *shape {
        Shape::Circle { center, .. } => {
            let t = closest_param(a, b, center);
            (!surely_beyond(shape, a.lerp(b, t), dist)).then(|| at(t))
        }
        // The distance to a convex set is convex along the segment; its minimum lies at an endpoint
        // or at the segment point closest to a corner (a segment–edge minimum in the interior of
        // both needs them parallel, where an endpoint is as close).
        Shape::Box { center, half_extents: h } => {
            let corners = [
                center + Vec2::new(h.x, h.y),
                center + Vec2::new(-h.x, h.y),
                center + Vec2::new(h.x, -h.y),
                center + Vec2::new(-h.x, -h.y),
            ];
            let mut best = at(0.0);
            for t in std::iter::once(1.0).chain(corners.iter().map(|&c| closest_param(a, b, c))) {
                let c = at(t);
                if c.1 < best.1 {
                    best = c;
                }
            }
            Some(best)
        }
    }
}

/// The point of segment `a`–`b` closest to `shape` (deepest inside it when they overlap): its
/// parameter `t`, signed distance and the outward normal there.
pub(crate) fn closest_on_segment(shape: &Shape, a: Vec2, b: Vec2) -> (f64, f64, Vec2) {
    closest_within(shape, a, b, f64::INFINITY).expect("nothing is beyond an infinite distance")
}

#[cfg(test)]
mod tests {
    use super::*;
    use tmpd_geom::{Bounds, Obstacle};

    /// A small LCG in [-1, 1) (no dependency on a generator crate here).
    fn uniform(k: &mut u64) -> f64 {
        *k = k.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*k >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    #[test]
    fn the_kept_lists_hold_every_obstacle_within_contact_while_particles_drift() {
        let mut k = 7u64;
        let obstacles = (0..40)
            .map(|i| {
                let c = Vec2::new(0.9 * uniform(&mut k), 0.9 * uniform(&mut k));
                if i % 2 == 0 {
                    Obstacle::circle(c, 0.02 + 0.05 * uniform(&mut k).abs())
                } else {
                    Obstacle::rect(
                        c,
                        Vec2::new(0.02 + 0.04 * uniform(&mut k).abs(), 0.02 + 0.04 * uniform(&mut k).abs()),
                    )
                }
            })
            .collect();
        let scene = Scene::new(Bounds::square(1.0), obstacles);
        let (contact, drift) = (0.007, 0.012);
        let mut near = NearObstacles::new(&scene, 0.08, contact, drift);
        // A wandering cable of 300 particles 1–3 cm apart, and 50 drifts of it.
        let mut x = vec![Vec2::new(-0.8, -0.8)];
        for _ in 1..300 {
            let last = x[x.len() - 1];
            let step = Vec2::new(uniform(&mut k), uniform(&mut k)) * 0.02;
            x.push(Vec2::new((last.x + step.x).clamp(-1.0, 1.0), (last.y + step.y).clamp(-1.0, 1.0)));
        }
        near.refresh_if_moved(&x);
        for round in 0..50 {
            // Mostly within the drift, some particles beyond it (they fall back on the grid).
            let scale = if round % 5 == 4 { 3.0 * drift } else { drift };
            let y: Vec<Vec2> =
                x.iter().map(|&p| p + Vec2::new(uniform(&mut k), uniform(&mut k)) * (scale / 2f64.sqrt())).collect();
            near.track(&y);
            for i in 0..y.len() - 1 {
                let list = near.near(i, y[i], y[i + 1]);
                assert!(list.windows(2).all(|w| w[0] < w[1]), "ascending");
                for (j, o) in scene.obstacles.iter().enumerate() {
                    if closest_on_segment(&o.shape, y[i], y[i + 1]).1 <= contact {
                        assert!(list.contains(&(j as u32)), "round {round}, segment {i}: obstacle {j} missing");
                        assert!(!near.quiet(i), "round {round}, segment {i}: quiet beside obstacle {j}");
                    }
                }
            }
        }
    }

    #[test]
    fn closest_point_matches_the_exact_segment_distance() {
        let shapes = [
            Shape::Circle { center: Vec2::new(0.1, 0.2), radius: 0.1 },
            Shape::Box { center: Vec2::new(-0.2, 0.1), half_extents: Vec2::new(0.1, 0.05) },
        ];
        let mut k = 0u64;
        for s in &shapes {
            for i in 0..400 {
                k = k.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let f = |shift: u32| ((k >> shift) & 0xffff) as f64 / 65535.0 * 0.8 - 0.4;
                let a = Vec2::new(f(0), f(16));
                let b = a + Vec2::new(f(32), f(48)) * 0.1;
                let (t, d, _) = closest_on_segment(s, a, b);
                let exact = s.segment_sdf(a, b, 0.0);
                assert!((0.0..=1.0).contains(&t));
                if exact >= 0.0 {
                    assert!((d - exact).abs() < 1e-9, "case {i}: {d} vs {exact}");
                } else {
                    assert!(d < 0.0, "case {i}: an overlapping segment must report a point inside");
                }
            }
        }
    }

    #[test]
    fn beyond_passes_only_obstacles_the_exact_distance_finds_beyond() {
        let mut k = 11u64;
        let obstacles = (0..30)
            .map(|i| {
                let c = Vec2::new(0.5 * uniform(&mut k), 0.5 * uniform(&mut k));
                let h = Vec2::new(0.02 + 0.1 * uniform(&mut k).abs(), 0.02 + 0.1 * uniform(&mut k).abs());
                if i % 2 == 0 { Obstacle::circle(c, h.x) } else { Obstacle::rect(c, h) }
            })
            .collect();
        let scene = Scene::new(Bounds::square(1.0), obstacles);
        let near = NearObstacles::new(&scene, 0.08, 0.007, 0.012);
        let (mut skipped, mut kept, mut circles_skipped) = (0, 0, 0);
        for _ in 0..3000 {
            let a = Vec2::new(0.6 * uniform(&mut k), 0.6 * uniform(&mut k));
            let b = a + Vec2::new(uniform(&mut k), uniform(&mut k)) * 0.03;
            let (lo, hi) = (a.min(b), a.max(b));
            let dist = 0.05 * uniform(&mut k).abs();
            for (j, o) in scene.obstacles.iter().enumerate() {
                if near.beyond(j as u32, lo, hi, dist) {
                    skipped += 1;
                    assert!(closest_on_segment(&o.shape, a, b).1 > dist, "segment {a:?}–{b:?}, obstacle {j}");
                    assert!(o.shape.sdf_grad(a, 0.0).0 > dist);
                } else {
                    kept += 1;
                }
                // The circles' squared-distance skips: the same answer where they do not skip.
                let exact = closest_on_segment(&o.shape, a, b);
                match closest_within(&o.shape, a, b, dist) {
                    Some(c) => assert_eq!(c, exact),
                    None => {
                        circles_skipped += 1;
                        assert!(exact.1 > dist, "segment {a:?}–{b:?}, obstacle {j}");
                    }
                }
                if surely_beyond(&o.shape, a, dist) {
                    assert!(o.shape.sdf_grad(a, 0.0).0 > dist);
                }
            }
        }
        assert!(skipped > 1000 && kept > 1000, "both cases occur: {skipped} skipped, {kept} kept");
        assert!(circles_skipped > 1000, "{circles_skipped} circles skipped");
    }

    #[test]
    fn the_squared_distance_skip_holds_at_the_boundary() {
        // Points a rounding error either side of `radius + dist` from a circle: never skipped
        // where the exact distance is within `dist`.
        let circle = Shape::Circle { center: Vec2::new(0.3, -0.2), radius: 0.125 };
        for i in 0..1000 {
            let a = 0.0063 * i as f64;
            let dist = 0.007;
            for s in [-1e-15, 0.0, 1e-15] {
                let p = Vec2::new(0.3, -0.2) + Vec2::new(a.cos(), a.sin()) * (0.125 + dist + s);
                if surely_beyond(&circle, p, dist) {
                    assert!(circle.sdf_grad(p, 0.0).0 > dist);
                }
            }
            let far = Vec2::new(0.3, -0.2) + Vec2::new(a.cos(), a.sin()) * (0.125 + dist + 1e-6);
            assert!(surely_beyond(&circle, far, dist));
        }
    }
}
