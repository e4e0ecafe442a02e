//! A uniform grid of a scene's obstacles: each is listed in every cell that its bounding box,
//! grown by `reach`, overlaps, so whatever lies within `reach` of a point is among the obstacles of
//! that point's cell. The guidance's collision hinge and the cable's contacts look up their
//! neighbours here instead of testing every obstacle.

use crate::{Scene, Vec2};

/// Obstacle indices per cell of a uniform grid over the scene's bounds and its grown obstacles.
#[derive(Clone, Debug)]
pub struct ObstacleGrid {
    min: Vec2,
    inv_cell: f64,
    nx: usize,
    ny: usize,
    /// Cell `c`'s obstacles are `items[starts[c]..starts[c + 1]]`, ascending (scene order).
    starts: Vec<u32>,
    items: Vec<u32>,
}

impl ObstacleGrid {
    /// The grid of `scene`'s obstacles grown by `reach`, over the bounds and every grown box, in
    /// square cells: `cells` along the longer side, or fewer where a cell would be smaller than
    /// `min_cell`.
    pub fn new(scene: &Scene, reach: f64, cells: usize, min_cell: f64) -> Self {
        let r = Vec2::new(reach, reach);
        let boxes: Vec<(Vec2, Vec2)> = scene
            .obstacles
            .iter()
            .map(|o| {
                let (lo, hi) = o.shape.aabb();
                (lo - r, hi + r)
            })
            .collect();
        let (mut min, mut max) = (scene.bounds.min, scene.bounds.max);
        for (a, b) in &boxes {
            min = min.min(*a);
            max = max.max(*b);
        }
        let size = max - min;
        let cell = (size.x.max(size.y) / cells.max(1) as f64).max(min_cell).max(1e-12);
        let nx = ((size.x / cell).ceil() as usize).max(1);
        let ny = ((size.y / cell).ceil() as usize).max(1);
        let mut grid = Self { min, inv_cell: 1.0 / cell, nx, ny, starts: Vec::new(), items: Vec::new() };
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); nx * ny];
        for (k, (a, b)) in boxes.iter().enumerate() {
            let ((x0, y0), (x1, y1)) = (grid.cell_xy(*a), grid.cell_xy(*b));
            for cy in y0..=y1 {
                for cx in x0..=x1 {
                    lists[cy * nx + cx].push(k as u32);
                }
            }
        }
        grid.starts.push(0);
        for l in &lists {
            grid.items.extend_from_slice(l);
            grid.starts.push(grid.items.len() as u32);
        }
        grid
    }

    /// The cell of `p`, clamped into the grid (monotone in each coordinate, so a point of a box
    /// falls between the cells of the box's corners).
    fn cell_xy(&self, p: Vec2) -> (usize, usize) {
        // `as usize` saturates (negative and NaN → 0).
        let at = |x: f64, lo: f64, n: usize| (((x - lo) * self.inv_cell) as usize).min(n - 1);
        (at(p.x, self.min.x, self.nx), at(p.y, self.min.y, self.ny))
    }

    /// The obstacles (indices into `scene.obstacles`, ascending) of `p`'s cell: every obstacle
    /// within `reach` of `p` is among them.
    pub fn near(&self, p: Vec2) -> &[u32] {
        let (cx, cy) = self.cell_xy(p);
        let c = cy * self.nx + cx;
        &self.items[self.starts[c] as usize..self.starts[c + 1] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Bounds, Obstacle};

    #[test]
    fn every_obstacle_within_reach_of_a_point_is_in_its_cell() {
        let obstacles = (0..30)
            .map(|k| {
                let c = Vec2::new(-1.2 + 0.08 * k as f64, 0.9 * (k as f64 * 1.3).sin());
                if k % 2 == 0 { Obstacle::circle(c, 0.05) } else { Obstacle::rect(c, Vec2::new(0.04, 0.02)) }
            })
            .collect();
        let scene = Scene::new(Bounds::square(1.0), obstacles);
        for (reach, cells, min_cell) in [(0.06, 32, 0.0), (0.02, 64, 0.02), (0.3, 64, 0.3)] {
            let grid = ObstacleGrid::new(&scene, reach, cells, min_cell);
            for i in 0..3000 {
                let p = Vec2::new(
                    -1.4 + 2.8 * ((i * 37) % 3000) as f64 / 3000.0,
                    -1.3 + 2.6 * ((i * 91) % 3000) as f64 / 3000.0,
                );
                let listed = grid.near(p);
                assert!(listed.windows(2).all(|w| w[0] < w[1]), "scene order");
                for (k, o) in scene.obstacles.iter().enumerate() {
                    if o.shape.sdf_grad(p, 0.0).0 <= reach {
                        assert!(listed.contains(&(k as u32)), "obstacle {k} near {p:?} (reach {reach})");
                    }
                }
            }
        }
    }
}
