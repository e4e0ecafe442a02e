//! Guidance costs with analytic gradients, batched over samples (MPD): a collision hinge on the
//! test scene's signed distance and a GP (constant-velocity) smoothness cost.

use serde::{Deserialize, Serialize};
use tmpd_geom::{ObstacleGrid, Scene, Shape, Vec2};

/// Cost weights and parameters (MPD's defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CostConfig {
    /// Weight of the collision hinge.
    pub collision_weight: f64,
    /// Clearance beyond the robot radius below which the hinge acts (MPD's 0.06 is 0.05 + 0.01).
    pub collision_margin: f64,
    /// Points interpolated on each segment for the hinge, besides the waypoints (MPD's
    /// `interpolate_trajectories_for_collision`): a path is checked segment by segment, and a
    /// segment whose ends are clear can still cut an obstacle's corner.
    pub collision_interpolation: usize,
    /// Weight of the smoothness cost. Not MPD's 1e-7: MPD's GP cost acts on position-velocity
    /// states, ours on positions only (Σ 4‖Δ²q‖² / (dt³ σ²)), a far stiffer cost. At 1e-7 one
    /// gradient step overshoots (the cost's curvature times the step is ~270 > 2) and the samples
    /// turn into zig-zags; 2e-10 keeps the step stable (curvature × step ≈ 0.5) and still smooths.
    pub smoothness_weight: f64,
    /// Time between waypoints of the GP prior.
    pub dt: f64,
    /// σ of the GP prior.
    pub sigma_gp: f64,
    /// Per-waypoint gradient norm limit (world units).
    pub clip: f64,
}

impl Default for CostConfig {
    fn default() -> Self {
        Self {
            collision_weight: 1e-2,
            collision_margin: 0.01,
            collision_interpolation: 2,
            smoothness_weight: 2e-10,
            dt: 5.0 / 64.0,
            sigma_gp: 1e-2,
            clip: 1.0,
        }
    }
}

/// The obstacles near a point, for the collision hinge: the hinge is zero farther than `reach`
/// (robot radius + margin) from an obstacle, so a point only needs the obstacles whose bounding
/// box, grown by `reach`, holds it — looked up in a [`ObstacleGrid`] cell, then tested exactly
/// (the sdf calls and box tests dominated the guided sampler's profile). Built once per batch.
pub struct NearObstacles<'a> {
    /// Each obstacle's grown box, in scene order.
    boxes: Vec<(Vec2, Vec2, &'a Shape)>,
    grid: ObstacleGrid,
}

/// Cells along the longer side of the grid.
const GRID_CELLS: usize = 32;

impl<'a> NearObstacles<'a> {
    /// `scene`'s obstacles grown by `reach`.
    pub fn new(scene: &'a Scene, reach: f64) -> Self {
        let r = Vec2::new(reach, reach);
        let boxes = scene
            .obstacles
            .iter()
            .map(|o| {
                let (lo, hi) = o.shape.aabb();
                (lo - r, hi + r, &o.shape)
            })
            .collect();
        Self { boxes, grid: ObstacleGrid::new(scene, reach, GRID_CELLS, 0.0) }
    }

    /// The obstacles whose grown box holds `p`, in scene order.
    fn near(&self, p: Vec2) -> impl Iterator<Item = &Shape> + '_ {
        self.grid.near(p).iter().filter_map(move |&k| {
            let (lo, hi, shape) = &self.boxes[k as usize];
            (p.x >= lo.x && p.y >= lo.y && p.x <= hi.x && p.y <= hi.y).then_some(*shape)
        })
    }
}

/// `J_coll = Σ_p Σ_o relu(margin − (sdf_o(p) − r))`, the four walls counted as obstacles, over the
/// waypoints and `interpolation` evenly spaced points inside each segment, adding `∂J/∂q_i` to
/// `grad` (an interpolated point passes its gradient to the segment's two ends by its
/// interpolation weights). Summed over the obstacles, not the nearest one only (MPD): in a narrow
/// passage the pushes of its two sides balance in the middle, where the nearest-obstacle gradient
/// flips from side to side and never settles.
pub fn collision_cost(
    scene: &Scene,
    robot_radius: f64,
    margin: f64,
    interpolation: usize,
    traj: &[Vec2],
    grad: &mut [Vec2],
) -> f64 {
    let near = NearObstacles::new(scene, robot_radius + margin);
    collision_cost_on(&near, scene, robot_radius, margin, interpolation, traj, grad).0
}

/// [`collision_cost`] on prepared [`NearObstacles`] (grown by `robot_radius + margin`), and the
/// least clearance of the checked points (`margin` where none comes within it).
fn collision_cost_on(
    near: &NearObstacles,
    scene: &Scene,
    robot_radius: f64,
    margin: f64,
    interpolation: usize,
    traj: &[Vec2],
    grad: &mut [Vec2],
) -> (f64, f64) {
    let (mut j, mut least) = (0.0, margin);
    let mut hinge = |p: Vec2| {
        let mut g = None;
        for shape in near.near(p) {
            let (d, n) = shape.sdf_grad(p, robot_radius);
            if d < margin {
                j += margin - d;
                least = least.min(d);
                g = Some(g.unwrap_or_default() + n);
            }
        }
        // The walls too (ours; MPD's cost sees the obstacles only): the free check rejects a path
        // that leaves the bounds, and unguided samples do — hot schedules most.
        let (lo, hi) = (scene.bounds.min, scene.bounds.max);
        for (d, n) in [
            (p.x - lo.x, Vec2::new(1.0, 0.0)),
            (hi.x - p.x, Vec2::new(-1.0, 0.0)),
            (p.y - lo.y, Vec2::new(0.0, 1.0)),
            (hi.y - p.y, Vec2::new(0.0, -1.0)),
        ] {
            if d - robot_radius < margin {
                j += margin - (d - robot_radius);
                least = least.min(d - robot_radius);
                g = Some(g.unwrap_or_default() + n);
            }
        }
        g
    };
    for i in 0..traj.len() {
        if let Some(n) = hinge(traj[i]) {
            grad[i] = grad[i] - n;
        }
        if i + 1 < traj.len() {
            for k in 1..=interpolation {
                let s = k as f64 / (interpolation + 1) as f64;
                if let Some(n) = hinge(traj[i] + (traj[i + 1] - traj[i]) * s) {
                    grad[i] = grad[i] - n * (1.0 - s);
                    grad[i + 1] = grad[i + 1] - n * s;
                }
            }
        }
    }
    (j, least)
}

/// The GP prior's cost on finite-difference velocities, `Σ (4/dt) σ⁻² ‖Δ²q / dt‖²` (the
/// constant-velocity prior of GPMP with `v_i = (q_{i+1} − q_i)/dt`), adding its gradient to `grad`.
pub fn smoothness_cost(dt: f64, sigma_gp: f64, traj: &[Vec2], grad: &mut [Vec2]) -> f64 {
    let w = 4.0 / (dt * dt * dt * sigma_gp * sigma_gp);
    let mut j = 0.0;
    for i in 0..traj.len().saturating_sub(2) {
        let a = traj[i + 2] - traj[i + 1] * 2.0 + traj[i];
        j += w * a.norm2();
        let g = a * (2.0 * w);
        grad[i] = grad[i] + g;
        grad[i + 1] = grad[i + 1] - g * 2.0;
        grad[i + 2] = grad[i + 2] + g;
    }
    j
}

/// The guidance costs of one scene and robot radius, prepared once for a batch: its
/// [`NearObstacles`], so that a gradient allocates nothing (with the caller's scratch space).
pub struct Guidance<'a> {
    scene: &'a Scene,
    robot_radius: f64,
    cfg: &'a CostConfig,
    near: NearObstacles<'a>,
}

impl<'a> Guidance<'a> {
    /// The costs of `scene` for a robot of `robot_radius`.
    pub fn new(scene: &'a Scene, robot_radius: f64, cfg: &'a CostConfig) -> Self {
        Self { scene, robot_radius, cfg, near: NearObstacles::new(scene, robot_radius + cfg.collision_margin) }
    }

    /// The weighted guidance gradient of one trajectory into `out`: endpoints zeroed (they are
    /// inpainted) and each waypoint's gradient clipped to `cfg.clip`; `scratch` holds the two
    /// costs' gradients (any contents, resized here). Returns the weighted costs.
    pub fn gradient(&self, traj: &[Vec2], out: &mut [Vec2], scratch: &mut (Vec<Vec2>, Vec<Vec2>)) -> GuidanceCost {
        let (cfg, n) = (self.cfg, traj.len());
        let (gc, gs) = scratch;
        gc.clear();
        gc.resize(n, Vec2::default());
        gs.clear();
        gs.resize(n, Vec2::default());
        let (jc, clearance) = collision_cost_on(
            &self.near,
            self.scene,
            self.robot_radius,
            cfg.collision_margin,
            cfg.collision_interpolation,
            traj,
            gc,
        );
        let js = smoothness_cost(cfg.dt, cfg.sigma_gp, traj, gs);
        for i in 0..n {
            let g = gc[i] * cfg.collision_weight + gs[i] * cfg.smoothness_weight;
            let norm = g.norm();
            out[i] = if i == 0 || i + 1 == n {
                Vec2::default()
            } else if norm > cfg.clip {
                g * (cfg.clip / norm)
            } else {
                g
            };
        }
        GuidanceCost { collision: cfg.collision_weight * jc, smoothness: cfg.smoothness_weight * js, clearance }
    }
}

/// The weighted costs of one trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuidanceCost {
    /// The collision hinge: 0 where every checked point is clear by the margin.
    pub collision: f64,
    /// The smoothness cost.
    pub smoothness: f64,
    /// The least clearance (beyond the robot radius) of the points the hinge checks, up to the
    /// margin: negative where one of them is in an obstacle or a wall.
    pub clearance: f64,
}

/// [`Guidance::gradient`] of one trajectory, unprepared.
pub fn guidance_gradient(
    scene: &Scene,
    robot_radius: f64,
    cfg: &CostConfig,
    traj: &[Vec2],
    out: &mut [Vec2],
) -> GuidanceCost {
    Guidance::new(scene, robot_radius, cfg).gradient(traj, out, &mut (Vec::new(), Vec::new()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use tmpd_geom::{Bounds, Obstacle};

    fn scene() -> Scene {
        Scene {
            bounds: Bounds { min: Vec2::new(-1.0, -1.0), max: Vec2::new(1.0, 1.0) },
            obstacles: vec![
                Obstacle::circle(Vec2::new(0.0, 0.0), 0.2),
                Obstacle::rect(Vec2::new(0.5, 0.5), Vec2::new(0.1, 0.1)),
            ],
            name: None,
            source: None,
        }
    }

    fn traj() -> Vec<Vec2> {
        (0..16).map(|i| Vec2::new(-0.8 + 0.1 * i as f64, 0.1 + 0.03 * (i as f64).sin())).collect()
    }

    /// Central finite differences of a cost against its analytic gradient.
    fn check(cost: impl Fn(&[Vec2], &mut [Vec2]) -> f64) {
        let t = traj();
        let mut g = vec![Vec2::default(); t.len()];
        cost(&t, &mut g);
        let h = 1e-7;
        for i in 0..t.len() {
            for d in 0..2 {
                let mut p = t.clone();
                let mut m = t.clone();
                if d == 0 {
                    p[i].x += h;
                    m[i].x -= h;
                } else {
                    p[i].y += h;
                    m[i].y -= h;
                }
                let mut sink = vec![Vec2::default(); t.len()];
                let fd = (cost(&p, &mut sink) - cost(&m, &mut sink)) / (2.0 * h);
                let an = if d == 0 { g[i].x } else { g[i].y };
                assert!((fd - an).abs() <= 1e-5 * (1.0 + an.abs()), "waypoint {i} dim {d}: {fd} vs {an}");
            }
        }
    }

    #[test]
    fn gradients_match_finite_differences() {
        let s = scene();
        check(|t, g| collision_cost(&s, 0.05, 0.01, 0, t, g));
        // The same path near (and beyond) the left wall and the floor.
        let walls = Scene { bounds: Bounds { min: Vec2::new(-0.83, 0.08), max: Vec2::new(1.0, 1.0) }, ..scene() };
        check(|t, g| collision_cost(&walls, 0.05, 0.01, 1, t, g));
        check(|t, g| collision_cost(&s, 0.05, 0.01, 3, t, g));
        check(|t, g| smoothness_cost(5.0 / 64.0, 1e-2, t, g));
    }

    #[test]
    fn the_pushes_of_a_narrow_passage_balance_in_its_middle() {
        // Two circles 0.11 apart: open for a robot of radius 0.05, with 0.005 to spare each side.
        let s = Scene {
            obstacles: vec![
                Obstacle::circle(Vec2::new(-0.255, 0.0), 0.2),
                Obstacle::circle(Vec2::new(0.255, 0.0), 0.2),
            ],
            ..scene()
        };
        let through = |x: f64| vec![Vec2::new(x, -0.5), Vec2::new(x, 0.0), Vec2::new(x, 0.5)];
        let mut g = vec![Vec2::default(); 3];
        collision_cost(&s, 0.05, 0.01, 0, &through(0.0), &mut g);
        assert!(g[1].norm() < 1e-12, "balanced in the middle: {:?}", g[1]);
        // Anywhere both sides are within the margin (so both clear) the pushes cancel too.
        let mut g = vec![Vec2::default(); 3];
        collision_cost(&s, 0.05, 0.01, 0, &through(0.004), &mut g);
        assert!(g[1].norm() < 1e-12, "{:?}", g[1]);
        // In the right circle only it acts, and descent (−g) moves back towards the middle.
        let mut g = vec![Vec2::default(); 3];
        collision_cost(&s, 0.05, 0.01, 0, &through(0.03), &mut g);
        assert!(g[1].x > 0.99 && g[1].y.abs() < 1e-12, "{:?}", g[1]);
    }

    #[test]
    fn the_grid_finds_every_obstacle_a_point_is_near() {
        // Many small obstacles, some beyond the bounds: the grid's hinge equals the sum over all.
        let mut obstacles = Vec::new();
        for k in 0..40 {
            let c = Vec2::new(-1.3 + 0.065 * k as f64, 0.9 * (k as f64 * 0.7).sin());
            obstacles.push(if k % 2 == 0 {
                Obstacle::circle(c, 0.04)
            } else {
                Obstacle::rect(c, Vec2::new(0.03, 0.05))
            });
        }
        let s = Scene { obstacles, ..scene() };
        let (r, margin) = (0.05, 0.01);
        let grid = NearObstacles::new(&s, r + margin);
        for i in 0..4000 {
            let p = Vec2::new(
                -1.5 + 3.0 * ((i * 37) % 4000) as f64 / 4000.0,
                -1.2 + 2.4 * ((i * 91) % 4000) as f64 / 4000.0,
            );
            let near: Vec<*const Shape> = grid.near(p).map(|sh| sh as *const Shape).collect();
            let brute: Vec<*const Shape> = s
                .obstacles
                .iter()
                .filter(|o| {
                    let (lo, hi) = o.shape.aabb();
                    let m = r + margin;
                    p.x >= lo.x - m && p.y >= lo.y - m && p.x <= hi.x + m && p.y <= hi.y + m
                })
                .map(|o| &o.shape as *const Shape)
                .collect();
            assert_eq!(near, brute, "at {p:?}");
        }
    }

    #[test]
    fn the_walls_push_inwards() {
        let s = Scene { obstacles: vec![], ..scene() };
        let t = [Vec2::new(0.0, 0.0), Vec2::new(0.97, -0.98), Vec2::new(0.0, 0.5)];
        let mut g = vec![Vec2::default(); 3];
        let j = collision_cost(&s, 0.05, 0.01, 0, &t, &mut g);
        assert!((j - (0.06 - 0.03 + 0.06 - 0.02)).abs() < 1e-12, "{j}");
        assert_eq!(g[1], Vec2::new(1.0, -1.0), "descent (−g) moves left and up");
        assert_eq!((g[0], g[2]), (Vec2::default(), Vec2::default()));
    }

    #[test]
    fn guidance_is_clipped_and_spares_the_endpoints() {
        let s = scene();
        let t = traj();
        let mut g = vec![Vec2::default(); t.len()];
        let cfg = CostConfig { clip: 0.005, ..CostConfig::default() };
        let j = guidance_gradient(&s, 0.05, &cfg, &t, &mut g);
        assert!(j.collision > 0.0 && j.smoothness > 0.0);
        assert_eq!(g[0], Vec2::default());
        assert_eq!(g[t.len() - 1], Vec2::default());
        assert!(g.iter().all(|v| v.norm() <= 0.005 + 1e-15));
        assert!(g.iter().any(|v| v.norm() > 0.0));
    }
}
