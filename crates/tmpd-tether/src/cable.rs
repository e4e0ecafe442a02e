//! The cable: an XPBD particle chain pinned at the anchor, dragged by the robot, kept gently taut
//! by a winch, in contact with the scene's obstacles: frictionless, or with Coulomb friction μ
//! (`CableConfig::friction`; the anchor end then may be held at a set tension, for the capstan
//! check).
//!
//! One substep (small-steps XPBD, one constraint pass per substep):
//! 1. damp and integrate the free particles, each move clamped to `max_move`;
//! 2. move the robot end along its path (kinematic) and let the winch pay out or reel in;
//! 3. project the distance constraints (rest length = cable length / segments), the optional
//!    bending constraints, the bounds, friction (if any), then segment–obstacle contacts;
//! 4. velocities from the position change.
//!
//! Because no particle moves more than `max_move < radius` per substep and every segment leaves a
//! substep at least (about) `radius` from every obstacle, no segment can jump across an obstacle:
//! the cable's homotopy class changes only continuously, as a real cable's does.

use crate::contact::{NearObstacles, closest_on_segment, closest_within, surely_beyond};
use crate::{CableConfig, TetherError};
use tmpd_geom::{Bounds, Scene, Vec2};

/// The simulated cable.
#[derive(Clone)]
pub struct Cable {
    cfg: CableConfig,
    grid: NearObstacles,
    bounds: Bounds,
    x: Vec<Vec2>,
    v: Vec<Vec2>,
    prev: Vec<Vec2>,
    length: f64,
    time: f64,
    steps: u64,
    length_limited: bool,
    min_clearance: f64,
    chain: Chain,
    stretch: f64,
    /// Each segment's tension (N) in the last substep: its constraint passes' multipliers / h².
    tension: Vec<f64>,
    /// Whether the anchor end is free, held by `base_tension` (else pinned).
    free_base: bool,
    /// Friction taken back from each particle this substep (m).
    friction_used: Vec<f64>,
}

/// How a settle phase ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settle {
    /// Substeps it took.
    pub steps: u64,
    /// Whether the cable came to rest before `settle_time`.
    pub converged: bool,
}

impl Cable {
    /// A cable of `cfg.initial_length` lying at `anchor` (which must be free by the cable radius).
    pub fn new(scene: &Scene, anchor: Vec2, cfg: &CableConfig) -> Result<Self, TetherError> {
        cfg.validate()?;
        if !anchor.is_finite() || !scene.point_is_free(anchor, cfg.radius) {
            return Err(TetherError::Blocked { what: "the anchor", point: anchor });
        }
        let n = cfg.particles;
        // Segments up to twice the longest rest length use the grid; longer ones (pulled hard)
        // are checked against every obstacle.
        let max_segment = 2.0 * cfg.max_length / (n - 1) as f64;
        let x = vec![anchor; n];
        Ok(Self {
            grid: NearObstacles::new(scene, max_segment, cfg.radius + cfg.max_move, 4.0 * cfg.max_move),
            bounds: scene.bounds,
            v: vec![Vec2::default(); n],
            prev: x.clone(),
            x,
            length: cfg.initial_length,
            time: 0.0,
            steps: 0,
            length_limited: false,
            min_clearance: f64::INFINITY,
            chain: Chain::default(),
            stretch: 0.0,
            tension: vec![0.0; n - 1],
            free_base: cfg.base_tension.is_some(),
            friction_used: Vec::new(),
            cfg: cfg.clone(),
        })
    }

    /// A cable laid along `points` (anchor first; at least `cfg.particles` apart along it,
    /// resampled to `cfg.particles` by arc length, its rest length the polyline's), at rest: the
    /// capstan check starts from a cable already wrapped round an obstacle.
    pub fn laid(scene: &Scene, points: &[Vec2], cfg: &CableConfig) -> Result<Self, TetherError> {
        let first = *points.first().ok_or(TetherError::EmptyPath)?;
        if let Some(i) = points.iter().position(|p| !p.is_finite()) {
            return Err(TetherError::NotFinite { index: i });
        }
        let length = tmpd_geom::polyline_length(points);
        let cfg = CableConfig {
            initial_length: length,
            max_length: cfg.max_length.max(length),
            min_length: cfg.min_length.min(length),
            ..cfg.clone()
        };
        let mut cable = Self::new(scene, first, &cfg)?;
        cable.x = tmpd_geom::resample_polyline(points, cfg.particles);
        cable.prev.copy_from_slice(&cable.x);
        cable.length = length;
        Ok(cable)
    }

    /// Sets every free particle sliding along the cable towards the robot end at `speed` (m/s):
    /// the capstan check starts its pull in steady motion, without the shock of setting the
    /// whole cable moving at once.
    pub fn set_sliding(&mut self, speed: f64) {
        let n = self.x.len();
        for j in 0..n {
            let d = self.x[(j + 1).min(n - 1)] - self.x[j.saturating_sub(1)];
            let len = d.norm();
            self.v[j] = if len > 1e-12 { d * (speed / len) } else { Vec2::default() };
        }
    }

    /// The pull test (issue 20) on a copy of the cable as it lies, unstretched: the anchor end let
    /// go and held at `base_tension`, no drag, no winch, the robot end pulled `distance` on along the
    /// cable's last direction at `speed` while the cable slides; the mean robot-end tension over
    /// the mean anchor-end tension in the second half of the pull. `None` where that pull would
    /// enter an obstacle or no tension builds.
    pub fn pull_test(&self, scene: &Scene, base_tension: f64, distance: f64, speed: f64) -> Option<f64> {
        let n = self.x.len();
        let end = self.end();
        let d = end - self.x[n.saturating_sub(5)];
        let len = d.norm();
        let target = end + d * (distance / len.max(1e-12));
        if len < 1e-9 || !scene.segment_is_free(end, target, self.cfg.radius) {
            return None;
        }
        self.clone().pull(base_tension, target, speed).ok().flatten()
    }

    /// The pull of [`Cable::pull_test`] and the capstan check, on this cable: unstretched, the
    /// anchor end let go and held at `base_tension`, no drag, no winch, the cable set sliding, the
    /// robot end pulled straight to `to` at `speed`; the mean robot-end tension over the mean
    /// anchor-end tension in the second half of the pull (a substep's is noisy: the chain's
    /// constraints act only when stretched). `None` where no tension builds at the base.
    pub(crate) fn pull(&mut self, base_tension: f64, to: Vec2, speed: f64) -> Result<Option<f64>, TetherError> {
        // Unstretched first: the winch's stretch would spring the freed base back.
        self.length = tmpd_geom::polyline_length(&self.x);
        self.cfg = CableConfig {
            base_tension: Some(base_tension),
            damping: 0.0,
            speed,
            min_length: self.length,
            max_length: self.length,
            initial_length: self.length,
            track_clearance: false,
            ..self.cfg.clone()
        };
        self.cfg.validate()?;
        self.free_base = true;
        self.set_sliding(speed);
        let from = self.end();
        let total = (from.dist(to) / speed / self.substep()).ceil();
        let (mut k, mut base, mut robot) = (0.0, 0.0, 0.0);
        self.follow(&[from, to], &mut |c| {
            k += 1.0;
            if k > 0.5 * total {
                let (b, r) = c.end_tensions();
                base += b;
                robot += r;
            }
        })?;
        Ok((base > 0.0).then(|| robot / base))
    }

    /// The particles, from the anchor to the robot end.
    pub fn points(&self) -> &[Vec2] {
        &self.x
    }
    /// Each segment's tension (N, unit particle mass) in the last substep, anchor first: the
    /// multipliers of its distance constraint over the substep's passes, divided by h².
    pub fn tensions(&self) -> &[f64] {
        &self.tension
    }
    /// The tension at the anchor end and at the robot end (the first and last segments').
    pub fn end_tensions(&self) -> (f64, f64) {
        (self.tension[0], self.tension[self.tension.len() - 1])
    }
    /// The robot end of the cable.
    pub fn end(&self) -> Vec2 {
        self.x[self.x.len() - 1]
    }
    /// Rest length of the cable paid out (m).
    pub fn length(&self) -> f64 {
        self.length
    }
    /// Polyline length / rest length − 1 (after the last substep).
    pub fn stretch(&self) -> f64 {
        self.stretch
    }
    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Substeps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }
    /// Whether the winch ever hit `max_length` (the cable then pulls harder than the winch holds).
    pub fn length_limited(&self) -> bool {
        self.length_limited
    }
    /// Smallest segment–obstacle distance at the end of a substep since the last
    /// [`Cable::reset_min_clearance`] (with `track_clearance`): negative if a segment ever entered an obstacle.
    pub fn min_clearance(&self) -> f64 {
        self.min_clearance
    }
    /// Restarts [`Cable::min_clearance`].
    pub fn reset_min_clearance(&mut self) {
        self.min_clearance = f64::INFINITY;
    }
    /// Kinetic energy (unit particle mass).
    pub fn kinetic_energy(&self) -> f64 {
        0.5 * self.v.iter().map(|v| v.norm2()).sum::<f64>()
    }
    /// Largest particle speed (m/s).
    pub fn max_speed(&self) -> f64 {
        self.v.iter().map(|&v| v.norm()).fold(0.0, f64::max)
    }
    /// Smallest distance from a cable segment to an obstacle (its surface, not inflated).
    /// Exact where it is at most the radius plus `max_move` (the contacts' reach); beyond, the
    /// distance to the nearest obstacle listed near the cable (or infinity).
    pub fn clearance(&self) -> f64 {
        self.x
            .windows(2)
            .enumerate()
            .map(|(i, w)| {
                let near = self.grid.near(i, w[0], w[1]).iter();
                near.map(|&k| closest_on_segment(self.grid.shape(k), w[0], w[1]).1).fold(f64::INFINITY, f64::min)
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// How fast the winch pays out or reels in (m/s): at least the robot speed, so it keeps up.
    fn winch_speed(&self) -> f64 {
        self.cfg.winch_speed.max(self.cfg.speed)
    }

    /// Substep length: neither the robot nor the winch moves the cable more than `max_move`.
    fn substep(&self) -> f64 {
        self.cfg.max_substep.min(self.cfg.max_move / self.winch_speed())
    }
    /// The substep length `h` (s).
    pub fn substep_length(&self) -> f64 {
        self.substep()
    }

    /// Drags the robot end along `path` (its first point must be the current end) at `cfg.speed`.
    /// `observe` sees the cable after every substep.
    pub fn follow(&mut self, path: &[Vec2], observe: &mut dyn FnMut(&Cable)) -> Result<(), TetherError> {
        let Some(&first) = path.first() else { return Ok(()) };
        if first.dist(self.end()) > 1e-6 {
            return Err(TetherError::Discontinuous { end: self.end(), start: first });
        }
        if let Some(i) = path.iter().position(|p| !p.is_finite()) {
            return Err(TetherError::NotFinite { index: i });
        }
        let h = self.substep();
        let ds = self.cfg.speed * h;
        for w in path.windows(2) {
            let len = w[0].dist(w[1]);
            let n = (len / ds).ceil().max(1.0) as usize;
            for k in 1..=n {
                self.substep_to(w[0].lerp(w[1], k as f64 / n as f64), h);
                observe(self);
            }
        }
        Ok(())
    }

    /// Lets the cable come to rest with the robot still (at most `cfg.settle_time`). At rest: the
    /// mean particle positions over the last `settle_window` moved less than
    /// `settle_speed · settle_window` from those of the window before (means, because a taut
    /// cable keeps a substep-scale jitter of about a millimetre), and the stretch is within
    /// `settle_stretch` of the winch's target.
    pub fn settle(&mut self, observe: &mut dyn FnMut(&Cable)) -> Settle {
        let h = self.substep();
        let end = self.end();
        let max = (self.cfg.settle_time / h).ceil() as u64;
        let window = ((self.cfg.settle_window / h).ceil() as u64).max(1);
        let n = self.x.len();
        let (mut sum, mut last) = (vec![Vec2::default(); n], None::<Vec<Vec2>>);
        for k in 1..=max {
            self.substep_to(end, h);
            observe(self);
            for (s, &p) in sum.iter_mut().zip(&self.x) {
                *s = *s + p;
            }
            if k % window == 0 {
                let mean: Vec<Vec2> = sum.iter().map(|&s| s * (1.0 / window as f64)).collect();
                sum.fill(Vec2::default());
                let drift = last.as_ref().map(|l| l.iter().zip(&mean).map(|(a, b)| a.dist(*b)).fold(0.0, f64::max));
                if drift.is_some_and(|d| d < self.cfg.settle_speed * self.cfg.settle_window)
                    && (self.stretch - self.cfg.target_stretch).abs() < self.cfg.settle_stretch
                {
                    return Settle { steps: k, converged: true };
                }
                last = Some(mean);
            }
        }
        Settle { steps: max, converged: false }
    }

    /// One substep of length `h` with the robot end moved to `robot`. The chain solve, friction
    /// and contacts are kept out of line (`inline(never)`): inlined here, the cable ran 10 % slower.
    fn substep_to(&mut self, robot: Vec2, h: f64) {
        let n = self.x.len();
        let cfg = &self.cfg;
        // 1. Damped, move-clamped integration of the free particles (unit mass, no gravity: the
        // cable lies on the plane of motion).
        let damp = (-cfg.damping * h).exp();
        self.prev.copy_from_slice(&self.x);
        self.grid.refresh_if_moved(&self.x);
        let first = usize::from(!self.free_base);
        if let Some(t) = cfg.base_tension {
            // The base winch pulls the anchor end back along the cable (unit mass).
            let d = self.x[0] - self.x[1];
            let len = d.norm();
            if len > 1e-12 {
                self.v[0] = self.v[0] + d * (h * t / len);
            }
        }
        for i in first..n - 1 {
            let mut d = self.v[i] * (damp * h);
            let len = d.norm();
            if len > cfg.max_move {
                d = d * (cfg.max_move / len);
            }
            self.x[i] = self.x[i] + d;
        }
        // 2. The robot end, and the winch: pay out when stretched beyond the target, reel in when
        // slack, by at most `max_move` per substep.
        self.x[n - 1] = robot;
        // The sensor is the stretch the last substep's constraints could not remove: zero when
        // slack, positive when the cable is pulled tight against the obstacles or the robot.
        let stretch = self.stretch;
        let top = (self.winch_speed() * h).min(cfg.max_move);
        let dl = (cfg.winch_relaxation * (stretch - cfg.target_stretch) * self.length).clamp(-top, top);
        let wanted = self.length + dl;
        self.length = wanted.clamp(cfg.min_length, cfg.max_length);
        self.length_limited |= wanted > cfg.max_length;
        // 3. Constraints (inverse masses 0 at the pinned ends). The chain's distance constraints
        // are solved together, exactly (linearised: a tridiagonal system), so the whole cable
        // answers a pull within one substep; a Gauss–Seidel pass moves tension one particle per
        // substep and leaves a long cable slack for minutes.
        let rest = self.length / (n - 1) as f64;
        let alpha = cfg.compliance / (h * h);
        let bending = cfg.bending_compliance.map(|c| c / (h * h));
        let r = Vec2::new(cfg.radius, cfg.radius);
        let (lo, hi) = (self.bounds.min + r, self.bounds.max - r);
        let free_base = self.free_base;
        self.tension.fill(0.0);
        self.friction_used.clear();
        self.friction_used.resize(n, 0.0);
        for _ in 0..cfg.iterations {
            self.chain.solve(&mut self.x, rest, alpha, free_base);
            for (t, dl) in self.tension.iter_mut().zip(&self.chain.rhs) {
                *t -= dl;
            }
            if let Some(alpha) = bending {
                for i in 0..n - 2 {
                    bend(&mut self.x, i, i + 2, 2.0 * rest, alpha, free_base);
                }
            }
            // No particle moves more than `max_move` in a substep before the contacts (so no
            // segment point does): a segment that ended the last substep `radius` clear of an
            // obstacle is at most `max_move < radius` into it, and its contact pushes it back out
            // on the side it came from. Contacts themselves are not clamped (they only push out).
            // (The square root only where the squared move exceeds max_move²: √(max_move²) rounds
            // back to max_move, so the comparison is the same.)
            let max_move = self.cfg.max_move;
            let max_move2 = max_move * max_move;
            for (p, &q) in self.x[first..n - 1].iter_mut().zip(&self.prev[first..n - 1]) {
                let d = *p - q;
                let len = if d.norm2() > max_move2 { d.norm() } else { 0.0 };
                let moved = if len > max_move { q + d * (max_move / len) } else { *p };
                *p = Vec2::new(moved.x.clamp(lo.x, hi.x), moved.y.clamp(lo.y, hi.y));
            }
            self.grid.track(&self.x);
            // Friction before the contacts, so that the pass still ends with every segment out.
            if self.cfg.friction > 0.0 {
                self.friction(first, rest);
            }
            self.contacts();
        }
        self.stretch = self.x.windows(2).map(|w| w[0].dist(w[1])).sum::<f64>() / self.length - 1.0;
        if self.cfg.track_clearance {
            self.min_clearance = self.min_clearance.min(self.clearance());
        }
        for t in &mut self.tension {
            *t /= h * h;
        }
        // 4. Velocities.
        for i in 0..n {
            self.v[i] = (self.x[i] - self.prev[i]) * (1.0 / h);
        }
        self.time += h;
        self.steps += 1;
    }

    /// Coulomb friction at the contacts, in each pass before its contacts (position-based, its
    /// multiplier accumulated over the substep's passes as in XPBD): the normal multiplier of a
    /// particle is what its two segments' tension multipliers press it onto the obstacle with
    /// (force balance), and friction takes back up to μ times that, over the whole substep, of
    /// its tangential move since the substep began. The chain solve of the next pass pulls a held
    /// particle on again, so a cable the robot drags slides with friction μN at every contact
    /// (but for a particle with a segment stretched past [`FRICTION_MAX_STRETCH`]).
    #[inline(never)] // see Cable::substep_to
    fn friction(&mut self, first: usize, rest: f64) {
        let n = self.x.len();
        let (mu, reach) = (self.cfg.friction, self.cfg.radius + self.cfg.max_move);
        let torn = FRICTION_MAX_STRETCH * rest;
        // A segment's direction from the particle, and its length.
        let toward = |d: Vec2| {
            let len = d.norm();
            (if len > 1e-12 { d * (1.0 / len) } else { Vec2::default() }, len)
        };
        for j in first..n - 1 {
            // Every obstacle within `reach` of particle j is near its segment j.
            // (Nor where no segment of it pulls: friction then takes nothing.)
            if self.grid.quiet(j) || (self.tension[j] == 0.0 && (j == 0 || self.tension[j - 1] == 0.0)) {
                continue;
            }
            let x = self.x[j];
            // The force its segments press it with, made at its first obstacle within reach.
            let mut press_with = None;
            for &k in self.grid.near(j, x, self.x[j + 1]) {
                let shape = self.grid.shape(k);
                if self.grid.beyond(k, x, x, reach) || surely_beyond(shape, x, reach) {
                    continue;
                }
                let (d, normal) = shape.sdf_grad(x, 0.0);
                if d > reach {
                    continue;
                }
                let f = match press_with {
                    Some(f) => f,
                    None => {
                        // A segment past 1.5× its rest length is the chain failing to keep up
                        // with a robot that friction holds back, not the inextensible cable of
                        // the capstan law: holding it on runs away (segments at 10× rest length,
                        // a particle flung into an obstacle).
                        let (up, up_len) = toward(self.x[j + 1] - x);
                        let (down, down_len) = if j > 0 { toward(self.x[j - 1] - x) } else { (Vec2::default(), 0.0) };
                        if up_len > torn || down_len > torn {
                            break;
                        }
                        // Position-level multipliers so far this substep (tension · h²).
                        let f = if j > 0 {
                            up * self.tension[j] + down * self.tension[j - 1]
                        } else {
                            up * self.tension[j]
                        };
                        *press_with.insert(f)
                    }
                };
                let press = -f.dot(normal);
                if press <= 0.0 {
                    continue;
                }
                let moved = x - self.prev[j];
                let tangential = moved - normal * moved.dot(normal);
                let len = tangential.norm();
                let take = (mu * press - self.friction_used[j]).min(len);
                if take > 0.0 && len > 0.0 {
                    self.x[j] = self.x[j] - tangential * (take / len);
                    self.friction_used[j] += take;
                }
            }
            self.grid.moved(j, self.x[j]);
        }
    }

    /// Pushes every segment out of the obstacles to the cable radius (one Gauss–Seidel pass).
    #[inline(never)] // see Cable::substep_to
    fn contacts(&mut self) {
        let n = self.x.len();
        let radius = self.cfg.radius;
        let free_base = self.free_base;
        for i in 0..n - 1 {
            if self.grid.quiet(i) {
                continue;
            }
            let (a, b) = (self.x[i], self.x[i + 1]);
            let (wa, wb) = (inv_mass(i, n, free_base), inv_mass(i + 1, n, free_base));
            let mut pushed = false;
            let (lo, hi) = (a.min(b), a.max(b));
            for &k in self.grid.near(i, a, b) {
                if self.grid.beyond(k, lo, hi, radius) {
                    continue;
                }
                let Some((t, d, normal)) = closest_within(self.grid.shape(k), a, b, radius) else { continue };
                let c = d - radius;
                let denom = wa * (1.0 - t) * (1.0 - t) + wb * t * t;
                if c < 0.0 && denom > 1e-12 {
                    let push = -c / denom;
                    self.x[i] = self.x[i] + normal * (wa * (1.0 - t) * push);
                    self.x[i + 1] = self.x[i + 1] + normal * (wb * t * push);
                    pushed = true;
                }
            }
            if pushed {
                self.grid.moved(i, self.x[i]);
                self.grid.moved(i + 1, self.x[i + 1]);
            }
        }
    }
}

/// Friction holds a particle only while both its segments are at most this times their rest
/// length.
const FRICTION_MAX_STRETCH: f64 = 1.5;

/// Inverse mass of particle `i` of `n`: the robot end is pinned, and the anchor unless it is
/// free (held by a set tension).
fn inv_mass(i: usize, n: usize, free_base: bool) -> f64 {
    if i == n - 1 || (i == 0 && !free_base) { 0.0 } else { 1.0 }
}

/// Projects the XPBD bending constraint `|x_j − x_i| ≥ rest` (resists folding, never stretching).
fn bend(x: &mut [Vec2], i: usize, j: usize, rest: f64, alpha: f64, free_base: bool) {
    let n = x.len();
    let (wi, wj) = (inv_mass(i, n, free_base), inv_mass(j, n, free_base));
    let d = x[j] - x[i];
    let len = d.norm();
    let c = len - rest;
    if len < 1e-12 || wi + wj == 0.0 || c >= 0.0 {
        return;
    }
    let dir = d * (1.0 / len);
    let dl = -c / (wi + wj + alpha);
    x[i] = x[i] - dir * (wi * dl);
    x[j] = x[j] + dir * (wj * dl);
}

/// Scratch of the exact chain solve.
#[derive(Clone, Default)]
struct Chain {
    dir: Vec<Vec2>,
    rhs: Vec<f64>,
    off: Vec<f64>,
    /// The eliminations' multipliers: `c_{i}/p_i` from the top half, `c_{i−1}/s_i` from the bottom.
    factor: Vec<f64>,
}

impl Chain {
    /// One linearised XPBD step for all constraints `|x_{i+1} − x_i| ≤ rest` at once (the active
    /// ones, stretched at the start):
    /// `(J W Jᵀ + α) Δλ = −C`, tridiagonal because constraints `i` and `i + 1` share particle
    /// `i + 1`; symmetric positive definite for `α > 0`, so elimination needs no pivoting.
    /// Then `Δx = W Jᵀ Δλ`.
    /// `rhs` holds the multipliers `Δλ` afterwards (≤ 0: a stretched segment pulls).
    #[inline(never)] // see Cable::substep_to
    fn solve(&mut self, x: &mut [Vec2], rest: f64, alpha: f64, free_base: bool) {
        let n = x.len();
        let m = n - 1;
        let w = |i: usize| inv_mass(i, n, free_base);
        self.dir.resize(m, Vec2::default());
        self.rhs.resize(m, 0.0);
        for ((d, r), s) in self.dir.iter_mut().zip(&mut self.rhs).zip(x.windows(2)) {
            let e = s[1] - s[0];
            let len = e.norm();
            // A cable pulls but never pushes: only stretched segments are constrained (a slack
            // straight cable would otherwise buckle into zig-zags). Coincident particles (cable
            // paid out at one point) carry no constraint either.
            // (Both values made and one kept, with no branch, so that the loop vectorises.)
            let (unit, on) = (e * (1.0 / len), len >= 1e-12 && len > rest);
            (*d, *r) = if on { (unit, rest - len) } else { (Vec2::default(), 0.0) };
        }
        // A_ii = w_i + w_{i+1} + α, A_{i,i+1} = c_i = −w_{i+1} (d_i · d_{i+1}), computed before the
        // eliminations. Those are chains of dependent divisions, one per row, so the system is
        // eliminated from both ends at once (a twisted factorisation): two chains of half the
        // length, interleaved, that meet at row `k`.
        self.off.clear();
        self.off.extend(self.dir.windows(2).enumerate().map(|(i, d)| -w(i + 1) * d[0].dot(d[1])));
        self.off.push(0.0);
        self.factor.resize(m, 0.0);
        let k = m / 2;
        let diag = |i: usize| w(i) + w(i + 1) + alpha;
        // Top: rows 0..k, pivot p_i = A_ii − c_{i−1}·factor_{i−1}; rhs_i becomes (its row's
        // eliminated right side) / p_i, factor_i = c_i / p_i.
        // Bottom: rows m−1 down to k+1, pivot s_i = A_ii − c_i·factor_{i+1}; rhs_i as above,
        // factor_i = c_{i−1} / s_i.
        let (mut top_f, mut top_l, mut bot_f, mut bot_l) = (0.0, 0.0, 0.0, 0.0);
        for j in 0..k.max(m - 1 - k) {
            if j < m - 1 - k {
                let i = m - 1 - j;
                let (c, cb) = (self.off[i], self.off[i - 1]);
                let s = diag(i) - c * bot_f;
                bot_l = (self.rhs[i] - c * bot_l) / s;
                bot_f = cb / s;
                self.rhs[i] = bot_l;
                self.factor[i] = bot_f;
            }
            if j < k {
                let c_up = if j > 0 { self.off[j - 1] } else { 0.0 };
                let p = diag(j) - c_up * top_f;
                top_l = (self.rhs[j] - c_up * top_l) / p;
                top_f = self.off[j] / p;
                self.rhs[j] = top_l;
                self.factor[j] = top_f;
            }
        }
        // Row k, both sides eliminated into it.
        let c_up = if k > 0 { self.off[k - 1] } else { 0.0 };
        let c_down = if k + 1 < m { self.off[k] } else { 0.0 };
        let mid = (self.rhs[k] - c_up * top_l - c_down * bot_l) / (diag(k) - c_up * top_f - c_down * bot_f);
        self.rhs[k] = mid;
        // Substitution outwards from row k, both halves at once.
        let (mut up, mut down) = (mid, mid);
        for j in 1..=k.max(m - 1 - k) {
            if j <= k {
                let i = k - j;
                up = self.rhs[i] - self.factor[i] * up;
                self.rhs[i] = up;
            }
            if k + j < m {
                let i = k + j;
                down = self.rhs[i] - self.factor[i] * down;
                self.rhs[i] = down;
            }
        }
        // Δx_j = w_j (d_{j−1} Δλ_{j−1} − d_j Δλ_j).
        for (j, p) in x.iter_mut().enumerate().take(n - 1) {
            let back = if j > 0 { self.dir[j - 1] * self.rhs[j - 1] } else { Vec2::default() };
            *p = *p + (back - self.dir[j] * self.rhs[j]) * w(j);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_chain_solve_satisfies_its_tridiagonal_system() {
        // Every size from one segment up (the elimination runs from both ends and meets in the
        // middle, so odd and even counts differ), two shapes each: a zig-zag whose every other
        // segment is slack, and a bent line whose segments are all stretched (so every row is
        // coupled to its neighbours); both ends pinned, then the base free.
        let zigzag =
            |i: usize| Vec2::new(0.013 * i as f64, if i.is_multiple_of(2) { 0.0 } else { 0.004 + 0.001 * i as f64 });
        let bent = |i: usize| {
            let a = 0.3 * i as f64;
            Vec2::new(0.1 * a.sin(), 0.1 * (1.0 - a.cos()) + 0.002 * (i % 3) as f64)
        };
        let (rest, alpha) = (0.012, 0.3);
        for (size, shape, free_base) in (2..14).flat_map(|n| [(n, 0, false), (n, 0, true), (n, 1, false), (n, 1, true)])
        {
            let x0: Vec<Vec2> = (0..size).map(|i| if shape == 0 { zigzag(i) } else { bent(i) }).collect();
            let mut x = x0.clone();
            let mut chain = Chain::default();
            chain.solve(&mut x, rest, alpha, free_base);
            let (n, m) = (x0.len(), x0.len() - 1);
            let w = |i: usize| inv_mass(i, n, free_base);
            // (J W Jᵀ + α) Δλ = −C over the stretched segments, Δλ = 0 on the slack ones.
            for i in 0..m {
                let (d, len) = ((x0[i + 1] - x0[i]) * (1.0 / x0[i].dist(x0[i + 1])), x0[i].dist(x0[i + 1]));
                if len <= rest {
                    assert_eq!(chain.rhs[i], 0.0, "slack segment {i}");
                    continue;
                }
                let mut row = (w(i) + w(i + 1) + alpha) * chain.rhs[i];
                if i > 0 {
                    row -= w(i) * chain.dir[i - 1].dot(d) * chain.rhs[i - 1];
                }
                if i + 1 < m {
                    row -= w(i + 1) * d.dot(chain.dir[i + 1]) * chain.rhs[i + 1];
                }
                assert!((row - (rest - len)).abs() < 1e-15, "row {i}: {row} vs {}", rest - len);
            }
            // Δx = W Jᵀ Δλ: pinned particles stay, the rest move along their segments.
            assert_eq!(x[n - 1], x0[n - 1]);
            assert_eq!(x[0] == x0[0], !free_base);
            for j in 1..n - 1 {
                let want = chain.dir[j - 1] * chain.rhs[j - 1] - chain.dir[j] * chain.rhs[j];
                assert!((x[j] - x0[j] - want).norm() < 1e-15, "particle {j}");
            }
        }
    }
}
