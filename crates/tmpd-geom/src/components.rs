//! Connected components of a robot's free space, approximated from inside on a lattice: lattice
//! points with the robot's clearance, joined to their 4 neighbours by collision-free straight
//! moves (exact segment tests). Random scenes leave pockets a robot cannot leave; drawing a trial's
//! waypoints or a dataset's start/goal pair in one component keeps a plan from being asked for a
//! path that does not exist.

use crate::{Bounds, Scene, Vec2};

/// A regular lattice over the scene bounds: point `(i, j)` lies at
/// `origin + ((i, j) + offset) · step`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lattice {
    origin: Vec2,
    step: Vec2,
    /// Where each point lies in its cell: 0 at the cell's lower-left corner, 0.5 at its centre.
    offset: f64,
    nx: usize,
    ny: usize,
}

impl Lattice {
    /// The most points a lattice may have (its grids hold a label per point).
    pub const MAX_POINTS: usize = 1 << 24;

    /// Points `spacing` apart from the lower-left corner of `bounds`, as many as fit; `None` when
    /// `spacing` is not a positive number or the lattice would exceed [`Lattice::MAX_POINTS`].
    pub fn corners(bounds: &Bounds, spacing: f64) -> Option<Self> {
        if !(spacing.is_finite() && spacing > 0.0) {
            return None;
        }
        let size = bounds.size();
        let count = |extent: f64| {
            let n = (extent / spacing).floor();
            (n.is_finite() && n >= 0.0 && n < Self::MAX_POINTS as f64).then(|| n as usize + 1)
        };
        let (nx, ny) = (count(size.x)?, count(size.y)?);
        Self::checked(Self { origin: bounds.min, step: Vec2::new(spacing, spacing), offset: 0.0, nx, ny })
    }

    /// The centres of `cells × cells` equal cells covering `bounds`; `None` when `cells` is 0 or
    /// the lattice would exceed [`Lattice::MAX_POINTS`].
    pub fn cell_centres(bounds: &Bounds, cells: usize) -> Option<Self> {
        let (lo, hi) = (bounds.min, bounds.max);
        let step = Vec2::new((hi.x - lo.x) / cells as f64, (hi.y - lo.y) / cells as f64);
        Self::checked(Self { origin: lo, step, offset: 0.5, nx: cells, ny: cells })
    }

    fn checked(self) -> Option<Self> {
        let n = self.nx.checked_mul(self.ny)?;
        (n > 0 && n <= Self::MAX_POINTS).then_some(self)
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    /// Whether the lattice has no points (never: the constructors refuse one).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Point `(i, j)`.
    pub fn point(&self, i: usize, j: usize) -> Vec2 {
        let o = self.origin;
        Vec2::new(o.x + (i as f64 + self.offset) * self.step.x, o.y + (j as f64 + self.offset) * self.step.y)
    }

    /// The index of `p` along one axis, in lattice units, before rounding.
    fn coordinate(&self, p: Vec2) -> (f64, f64) {
        ((p.x - self.origin.x) / self.step.x, (p.y - self.origin.y) / self.step.y)
    }
}

/// One connected component of the free space (equal for points the robot can move between).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ComponentId(u32);

/// The connected components of a robot's free space on a [`Lattice`].
#[derive(Clone, Debug)]
pub struct Components {
    lattice: Lattice,
    radius: f64,
    /// Component of each point (the index of its first point in scan order); `NONE` = blocked.
    label: Vec<u32>,
}

impl Components {
    const NONE: u32 = u32::MAX;

    /// Labels the free space of a robot of radius `radius` on `lattice` (a flood fill).
    pub fn new(scene: &Scene, radius: f64, lattice: Lattice) -> Self {
        let (nx, ny) = (lattice.nx, lattice.ny);
        let at = |k: usize| lattice.point(k % nx, k / nx);
        let free: Vec<bool> = (0..nx * ny).map(|k| scene.point_is_free(at(k), radius)).collect();
        let mut label = vec![Self::NONE; nx * ny];
        let mut stack = Vec::new();
        for seed in 0..nx * ny {
            if !free[seed] || label[seed] != Self::NONE {
                continue;
            }
            // MAX_POINTS keeps every index below NONE.
            label[seed] = seed as u32;
            stack.push(seed);
            while let Some(k) = stack.pop() {
                let (i, j) = (k % nx, k / nx);
                let nbrs = [
                    (i + 1 < nx).then(|| k + 1),
                    (i > 0).then(|| k - 1),
                    (j + 1 < ny).then(|| k + nx),
                    (j > 0).then(|| k - nx),
                ];
                for n in nbrs.into_iter().flatten() {
                    if free[n] && label[n] == Self::NONE && scene.segment_is_free(at(k), at(n), radius) {
                        label[n] = seed as u32;
                        stack.push(n);
                    }
                }
            }
        }
        Self { lattice, radius, label }
    }

    /// Whether no lattice point has the robot's clearance (the robot has no room on the scene).
    pub fn is_empty(&self) -> bool {
        self.label.iter().all(|&l| l == Self::NONE)
    }

    /// The component with the most lattice points (of equal ones, the first in scan order).
    pub fn largest(&self) -> Option<ComponentId> {
        let mut count = vec![0usize; self.label.len()];
        for &l in self.label.iter().filter(|&&l| l != Self::NONE) {
            count[l as usize] += 1;
        }
        // Labels are first indices, so the first maximum is the first component in scan order.
        let best = count.iter().enumerate().fold(None, |best: Option<(usize, usize)>, (l, &n)| match best {
            Some((_, m)) if m >= n => best,
            _ if n > 0 => Some((l, n)),
            _ => best,
        });
        best.map(|(l, _)| ComponentId(l as u32))
    }

    /// The component of a free point `p`: that of a surrounding lattice point that `p` sees by a
    /// collision-free straight move (exact), so `p` is truly connected to it.
    pub fn component(&self, scene: &Scene, p: Vec2) -> Option<ComponentId> {
        let l = &self.lattice;
        let (x, y) = l.coordinate(p);
        let (fi, fj) = ((x - l.offset).floor() as isize, (y - l.offset).floor() as isize);
        for (di, dj) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let (i, j) = (fi + di, fj + dj);
            if i < 0 || j < 0 || i as usize >= l.nx || j as usize >= l.ny {
                continue;
            }
            let (i, j) = (i as usize, j as usize);
            let label = self.label[j * l.nx + i];
            if label != Self::NONE && scene.segment_is_free(p, l.point(i, j), self.radius) {
                return Some(ComponentId(label));
            }
        }
        None
    }

    /// The component of the lattice point nearest `p` (points outside the lattice take the
    /// nearest edge point): no exact test, so a cheap filter only, and `None` for a point whose
    /// nearest lattice point is blocked.
    pub fn nearest(&self, p: Vec2) -> Option<ComponentId> {
        let l = &self.lattice;
        let (x, y) = l.coordinate(p);
        let index = |v: f64, n: usize| ((v + (0.5 - l.offset)).floor().max(0.0) as usize).min(n - 1);
        let label = self.label[index(y, l.ny) * l.nx + index(x, l.nx)];
        (label != Self::NONE).then_some(ComponentId(label))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Obstacle;

    /// A wall across the middle, its gap too narrow for a robot of radius 0.05 but not 0.02.
    fn wall() -> Scene {
        Scene::new(
            Bounds::square(1.0),
            vec![
                Obstacle::rect(Vec2::new(-0.53, 0.0), Vec2::new(0.5, 0.05)),
                Obstacle::rect(Vec2::new(0.53, 0.0), Vec2::new(0.5, 0.05)),
            ],
        )
    }

    #[test]
    fn components_separate_the_pockets_of_a_wall() {
        let scene = wall();
        let (below, above) = (Vec2::new(0.3, -0.6), Vec2::new(-0.3, 0.6));
        type Lookup = fn(&Components, &Scene, Vec2) -> Option<ComponentId>;
        let lookups: [Lookup; 2] = [|c, s, p| c.component(s, p), |c, _, p| c.nearest(p)];
        for lattice in [Lattice::corners(&scene.bounds, 0.01), Lattice::cell_centres(&scene.bounds, 200)] {
            let Some(lattice) = lattice else { panic!("a valid lattice") };
            let (tight, loose) = (Components::new(&scene, 0.05, lattice), Components::new(&scene, 0.02, lattice));
            for lookup in lookups {
                let (b, a) = (lookup(&tight, &scene, below), lookup(&tight, &scene, above));
                assert!(b.is_some() && a.is_some() && b != a);
                assert_eq!(lookup(&loose, &scene, below), lookup(&loose, &scene, above));
                assert_eq!(b, lookup(&tight, &scene, Vec2::new(-0.8, -0.9)));
                assert_eq!(lookup(&tight, &scene, Vec2::new(0.0, 0.0)), None, "inside the wall");
                assert!(tight.largest() == b || tight.largest() == a);
            }
        }
    }

    #[test]
    fn a_robot_too_large_for_the_scene_has_no_components() {
        let scene = wall();
        let Some(lattice) = Lattice::corners(&scene.bounds, 0.05) else { panic!("a valid lattice") };
        let c = Components::new(&scene, 1.5, lattice);
        assert!(c.is_empty());
        assert_eq!(c.largest(), None);
        assert_eq!(c.component(&scene, Vec2::new(0.0, 0.5)), None);
    }

    #[test]
    fn lattices_refuse_spacings_that_give_no_or_too_many_points() {
        let b = Bounds::square(1.0);
        for spacing in [0.0, -0.1, f64::NAN, f64::INFINITY, 1e-5] {
            assert_eq!(Lattice::corners(&b, spacing), None, "{spacing}");
        }
        assert_eq!(Lattice::cell_centres(&b, 0), None);
        assert_eq!(Lattice::cell_centres(&b, 1 << 13), None);
        let Some(l) = Lattice::corners(&b, 0.5) else { panic!("a valid lattice") };
        assert_eq!((l.len(), l.point(0, 0), l.point(4, 4)), (25, b.min, b.max));
        let Some(c) = Lattice::cell_centres(&b, 2) else { panic!("a valid lattice") };
        assert_eq!((c.len(), c.point(0, 0), c.point(1, 1)), (4, Vec2::new(-0.5, -0.5), Vec2::new(0.5, 0.5)));
    }
}
