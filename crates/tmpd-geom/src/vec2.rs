//! A plain 2D vector in `f64`, serialised as `[x, y]`.

use serde::{Deserialize, Serialize};
use std::ops::{Add, Mul, Neg, Sub};

/// A point or vector in the plane.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(from = "[f64; 2]", into = "[f64; 2]")]
pub struct Vec2 {
    /// x coordinate.
    pub x: f64,
    /// y coordinate.
    pub y: f64,
}

impl Vec2 {
    /// Creates a vector.
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }
    /// Dot product.
    pub fn dot(self, o: Self) -> f64 {
        self.x * o.x + self.y * o.y
    }
    /// z-component of the 3D cross product (positive when `o` is counter-clockwise of `self`).
    pub fn cross(self, o: Self) -> f64 {
        self.x * o.y - self.y * o.x
    }
    /// Euclidean norm, by `sqrt`: libm's overflow-safe `hypot` is several times slower and
    /// workspace coordinates are O(1).
    pub fn norm(self) -> f64 {
        self.norm2().sqrt()
    }
    /// Squared norm.
    pub fn norm2(self) -> f64 {
        self.dot(self)
    }
    /// Euclidean distance to `o`.
    pub fn dist(self, o: Self) -> f64 {
        (self - o).norm()
    }
    /// Both coordinates finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
    /// Component-wise absolute value.
    pub fn abs(self) -> Self {
        Self::new(self.x.abs(), self.y.abs())
    }
    /// Component-wise minimum.
    pub fn min(self, o: Self) -> Self {
        Self::new(self.x.min(o.x), self.y.min(o.y))
    }
    /// Component-wise maximum.
    pub fn max(self, o: Self) -> Self {
        Self::new(self.x.max(o.x), self.y.max(o.y))
    }
    /// Linear interpolation `self + t (o - self)`.
    pub fn lerp(self, o: Self, t: f64) -> Self {
        self + (o - self) * t
    }
}

impl From<[f64; 2]> for Vec2 {
    fn from(a: [f64; 2]) -> Self {
        Self::new(a[0], a[1])
    }
}
impl From<Vec2> for [f64; 2] {
    fn from(v: Vec2) -> Self {
        [v.x, v.y]
    }
}
impl Add for Vec2 {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self::new(self.x + o.x, self.y + o.y)
    }
}
impl Sub for Vec2 {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Self::new(self.x - o.x, self.y - o.y)
    }
}
impl Mul<f64> for Vec2 {
    type Output = Self;
    fn mul(self, s: f64) -> Self {
        Self::new(self.x * s, self.y * s)
    }
}
impl Neg for Vec2 {
    type Output = Self;
    fn neg(self) -> Self {
        Self::new(-self.x, -self.y)
    }
}

/// `atan2(y, x)` to within 1.2 × 10⁻⁵ rad (0 where both are zero), by a polynomial arctangent
/// (Abramowitz & Stegun 4.4.49) at a fraction of the cost: for sums of many small turns that a
/// slack covers (a tether's wrap followed move by move, bounds on it).
pub fn atan2_approx(y: f64, x: f64) -> f64 {
    let (ay, ax) = (y.abs(), x.abs());
    let (lo, hi) = (ay.min(ax), ay.max(ax));
    if hi == 0.0 {
        return 0.0;
    }
    let r = lo / hi;
    let r2 = r * r;
    let mut a = r * (0.9998660 + r2 * (-0.3302995 + r2 * (0.1801410 + r2 * (-0.0851330 + r2 * 0.0208351))));
    if ay > ax {
        a = std::f64::consts::FRAC_PI_2 - a;
    }
    if x < 0.0 {
        a = std::f64::consts::PI - a;
    }
    if y < 0.0 { -a } else { a }
}

/// Length of a polyline.
pub fn polyline_length(points: &[Vec2]) -> f64 {
    points.windows(2).map(|w| w[0].dist(w[1])).sum()
}

/// `Σ‖q[i+1] − 2q[i] + q[i−1]‖ / dt²` over the waypoints with `dt = 1/(H−1)`: the smoothness metric
/// of the benchmarks and of MPD's choice among samples (it fits the paper's magnitudes).
pub fn smoothness(points: &[Vec2]) -> f64 {
    let dt = 1.0 / (points.len().max(2) - 1) as f64;
    points.windows(3).map(|w| (w[2] - w[1] * 2.0 + w[0]).norm()).sum::<f64>() / (dt * dt)
}

/// `n` points evenly spaced by arc length along a polyline.
pub fn resample_polyline(path: &[Vec2], n: usize) -> Vec<Vec2> {
    let total = polyline_length(path);
    if path.len() < 2 || total == 0.0 || n < 2 {
        return vec![*path.first().unwrap_or(&Vec2::default()); n.max(1)];
    }
    let mut out = Vec::with_capacity(n);
    let (mut seg, mut done) = (0, 0.0);
    for k in 0..n {
        let target = total * k as f64 / (n - 1) as f64;
        while seg + 2 < path.len() && done + path[seg].dist(path[seg + 1]) < target {
            done += path[seg].dist(path[seg + 1]);
            seg += 1;
        }
        let len = path[seg].dist(path[seg + 1]);
        let t = if len > 0.0 { ((target - done) / len).clamp(0.0, 1.0) } else { 0.0 };
        out.push(path[seg].lerp(path[seg + 1], t));
    }
    out
}
