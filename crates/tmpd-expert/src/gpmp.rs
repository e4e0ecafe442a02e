//! GPMP (Mukadam et al.): trajectory optimisation on a constant-velocity Gaussian-process prior
//! with obstacle hinge factors, by damped Gauss–Newton on banded normal equations. MPD's σ's and
//! iteration count as defaults (reference README, "Expert data").

use crate::banded::Banded;
use serde::{Deserialize, Serialize};
use tmpd_geom::{Scene, Shape, Vec2};

/// GPMP parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GpmpConfig {
    /// Time between support points (MPD: 5 s over 64 points).
    pub dt: f64,
    /// Gauss–Newton iterations. MPD runs 500; on dense2d 150 leave fewer trajectories in collision
    /// (15 vs 18 of 94 measured) at a third of the cost, so 150 is ours.
    pub iterations: usize,
    /// Stop early once the largest update is below this.
    pub tolerance: f64,
    /// Step size applied to each Gauss–Newton update.
    pub step: f64,
    /// σ of the start-position prior.
    pub sigma_start: f64,
    /// σ of the goal-position prior.
    pub sigma_goal: f64,
    /// σ of the GP prior (`Q_c = σ² I`).
    pub sigma_gp: f64,
    /// σ of the obstacle hinge factors.
    pub sigma_coll: f64,
    /// Hinge margin beyond the robot radius: factors act where clearance < margin.
    pub margin: f64,
}

impl Default for GpmpConfig {
    fn default() -> Self {
        Self {
            dt: 5.0 / 64.0,
            iterations: 150,
            tolerance: 1e-7,
            step: 0.1,
            sigma_start: 1e-5,
            sigma_goal: 1e-5,
            sigma_gp: 1e-2,
            sigma_coll: 1e-5,
            margin: 0.02,
        }
    }
}

/// Optimises positions `init` (first = start, last = goal) and returns the optimised positions.
/// The state of each support point is `[x, y, vx, vy]`; velocities start from finite differences.
pub fn optimize(scene: &Scene, robot_radius: f64, init: &[Vec2], cfg: &GpmpConfig) -> Vec<Vec2> {
    let n = init.len();
    if n < 3 {
        return init.to_vec();
    }
    let (start, goal) = (init[0], init[n - 1]);
    let dt = cfg.dt;
    let mut s = vec![0.0; 4 * n];
    for i in 0..n {
        let (a, b) = (init[i.saturating_sub(1)], init[(i + 1).min(n - 1)]);
        let v = (b - a) * (1.0 / (dt * ((i + 1).min(n - 1) - i.saturating_sub(1)) as f64));
        s[4 * i..4 * i + 4].copy_from_slice(&[init[i].x, init[i].y, v.x, v.y]);
    }
    // Q⁻¹ = Q_c⁻¹ [[12/dt³, −6/dt²], [−6/dt², 4/dt]] per axis.
    let qc = 1.0 / (cfg.sigma_gp * cfg.sigma_gp);
    let q = [[12.0 / dt.powi(3) * qc, -6.0 / dt.powi(2) * qc], [-6.0 / dt.powi(2) * qc, 4.0 / dt * qc]];
    // J of a GP factor per axis: e = [p', v'] − [p + dt v, v] over (p, v, p', v').
    let jac = [[-1.0, -dt, 1.0, 0.0], [0.0, -1.0, 0.0, 1.0]];
    // The prior part of the normal matrix is constant: build it once.
    let mut h_prior = Banded::zeros(4 * n);
    for i in 0..n - 1 {
        for axis in 0..2 {
            let idx = [4 * i + axis, 4 * i + 2 + axis, 4 * (i + 1) + axis, 4 * (i + 1) + 2 + axis];
            for a in 0..4 {
                for b in 0..=a {
                    let v: f64 = (0..2).map(|r| (0..2).map(|c| jac[r][a] * q[r][c] * jac[c][b]).sum::<f64>()).sum();
                    h_prior.add(idx[a], idx[b], v);
                }
            }
        }
    }
    let (ws, wg, wc) = (1.0 / cfg.sigma_start.powi(2), 1.0 / cfg.sigma_goal.powi(2), 1.0 / cfg.sigma_coll.powi(2));
    for axis in 0..2 {
        h_prior.add(axis, axis, ws);
        h_prior.add(4 * (n - 1) + axis, 4 * (n - 1) + axis, wg);
    }
    let reach: Vec<(Vec2, f64, &Shape)> = scene
        .obstacles
        .iter()
        .map(|o| {
            let (lo, hi) = o.shape.aabb();
            (o.shape.center(), (hi - lo).norm() * 0.5, &o.shape)
        })
        .collect();
    for _ in 0..cfg.iterations {
        let mut h = h_prior.clone();
        let mut g = vec![0.0; 4 * n];
        for i in 0..n - 1 {
            for axis in 0..2 {
                let (p, v, p1, v1) =
                    (s[4 * i + axis], s[4 * i + 2 + axis], s[4 * (i + 1) + axis], s[4 * (i + 1) + 2 + axis]);
                let e = [p1 - p - dt * v, v1 - v];
                let idx = [4 * i + axis, 4 * i + 2 + axis, 4 * (i + 1) + axis, 4 * (i + 1) + 2 + axis];
                for a in 0..4 {
                    g[idx[a]] += (0..2).map(|r| jac[r][a] * (q[r][0] * e[0] + q[r][1] * e[1])).sum::<f64>();
                }
            }
        }
        for axis in 0..2 {
            g[axis] += ws * (s[axis] - [start.x, start.y][axis]);
            g[4 * (n - 1) + axis] += wg * (s[4 * (n - 1) + axis] - [goal.x, goal.y][axis]);
        }
        for i in 1..n - 1 {
            let x = Vec2::new(s[4 * i], s[4 * i + 1]);
            let Some((d, grad)) = near_sdf(&reach, x, robot_radius + cfg.margin) else { continue };
            let e = cfg.margin + robot_radius - d;
            if e > 0.0 {
                // e = margin − d(x), ∂e/∂x = −∇d.
                let jx = [-grad.x, -grad.y];
                for a in 0..2 {
                    g[4 * i + a] += wc * jx[a] * e;
                    for b in 0..=a {
                        h.add(4 * i + a, 4 * i + b, wc * jx[a] * jx[b]);
                    }
                }
            }
        }
        for v in &mut g {
            *v = -*v;
        }
        if h.solve(&mut g).is_none() {
            break;
        }
        let mut largest: f64 = 0.0;
        for (si, di) in s.iter_mut().zip(&g) {
            *si += cfg.step * di;
            largest = largest.max((cfg.step * di).abs());
        }
        if largest < cfg.tolerance {
            break;
        }
    }
    let mut out: Vec<Vec2> = (0..n).map(|i| Vec2::new(s[4 * i], s[4 * i + 1])).collect();
    // The priors hold the ends to σ = 1e-5; put them exactly where they belong.
    out[0] = start;
    out[n - 1] = goal;
    out
}

/// The signed distance (not inflated) and gradient of the nearest obstacle whose bounding circle
/// comes within `reach` of `x`; obstacles farther away cannot activate a hinge factor.
fn near_sdf(obstacles: &[(Vec2, f64, &Shape)], x: Vec2, reach: f64) -> Option<(f64, Vec2)> {
    let mut best: Option<(f64, Vec2)> = None;
    for &(c, bound, shape) in obstacles {
        let lower = (x - c).norm() - bound;
        if lower < reach && best.is_none_or(|b| lower < b.0) {
            let (d, g) = shape.sdf_grad(x, 0.0);
            if best.is_none_or(|b| d < b.0) {
                best = Some((d, g));
            }
        }
    }
    best
}
