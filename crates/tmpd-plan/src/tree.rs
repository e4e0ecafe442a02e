//! A search tree of 2D points with parent links and linear-scan nearest neighbours (the trees of
//! a 2D point robot stay small enough that a scan over a flat array beats a spatial index).

use tmpd_geom::Vec2;

/// Nodes and parents; node 0 is the root.
#[derive(Clone, Debug)]
pub(crate) struct Tree {
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    pub parent: Vec<u32>,
}

impl Tree {
    pub fn new(root: Vec2) -> Self {
        Self { xs: vec![root.x], ys: vec![root.y], parent: vec![u32::MAX] }
    }

    pub fn len(&self) -> usize {
        self.xs.len()
    }

    pub fn point(&self, i: usize) -> Vec2 {
        Vec2::new(self.xs[i], self.ys[i])
    }

    pub fn add(&mut self, p: Vec2, parent: usize) -> usize {
        self.xs.push(p.x);
        self.ys.push(p.y);
        self.parent.push(parent as u32);
        self.len() - 1
    }

    /// Index of the node nearest to `q`.
    pub fn nearest(&self, q: Vec2) -> usize {
        let mut best = (f64::INFINITY, 0);
        for (i, (x, y)) in self.xs.iter().zip(&self.ys).enumerate() {
            let d = (x - q.x) * (x - q.x) + (y - q.y) * (y - q.y);
            if d < best.0 {
                best = (d, i);
            }
        }
        best.1
    }

    /// The path from the root to node `i`.
    pub fn path_to(&self, mut i: usize) -> Vec<Vec2> {
        let mut p = vec![self.point(i)];
        while self.parent[i] != u32::MAX {
            i = self.parent[i] as usize;
            p.push(self.point(i));
        }
        p.reverse();
        p
    }
}

/// `from` moved towards `to` by at most `step`.
pub(crate) fn steer(from: Vec2, to: Vec2, step: f64) -> Vec2 {
    let d = from.dist(to);
    if d <= step { to } else { from.lerp(to, step / d) }
}
