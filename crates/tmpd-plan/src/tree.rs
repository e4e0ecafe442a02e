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

    /// Removes the last node added (one with no children yet).
    pub fn pop(&mut self) {
        debug_assert!(self.len() > 1, "the root stays");
        self.xs.pop();
        self.ys.pop();
        self.parent.pop();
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
    pub fn path_to(&self, i: usize) -> Vec<Vec2> {
        self.branch(i).into_iter().map(|k| self.point(k)).collect()
    }

    /// The nodes from the root to node `i`.
    pub fn branch(&self, mut i: usize) -> Vec<usize> {
        let mut b = vec![i];
        while self.parent[i] != u32::MAX {
            i = self.parent[i] as usize;
            b.push(i);
        }
        b.reverse();
        b
    }

    /// Takes node `i` (not the root) and every node below it out of the tree's nearest-neighbour
    /// queries: their points move to infinity, so no later extension starts from them.
    pub fn prune(&mut self, i: usize) {
        debug_assert!(i != 0, "the root is never pruned");
        self.xs[i] = f64::INFINITY;
        self.ys[i] = f64::INFINITY;
        // A child comes after its parent.
        for k in i + 1..self.len() {
            if self.xs[self.parent[k] as usize].is_infinite() {
                self.xs[k] = f64::INFINITY;
                self.ys[k] = f64::INFINITY;
            }
        }
    }
}

/// `from` moved towards `to` by at most `step`.
pub(crate) fn steer(from: Vec2, to: Vec2, step: f64) -> Vec2 {
    let d = from.dist(to);
    if d <= step { to } else { from.lerp(to, step / d) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pruned_node_and_its_subtree_are_never_nearest() {
        // 0 → 1 → 2, 0 → 3, 1 → 4: pruning 1 takes 1, 2 and 4 out, keeps 0 and 3.
        let mut t = Tree::new(Vec2::new(0.0, 0.0));
        let a = t.add(Vec2::new(1.0, 0.0), 0);
        let b = t.add(Vec2::new(2.0, 0.0), a);
        let c = t.add(Vec2::new(0.0, 1.0), 0);
        let d = t.add(Vec2::new(1.0, 1.0), a);
        assert_eq!(t.branch(b), vec![0, a, b]);
        t.prune(a);
        assert_eq!(t.nearest(Vec2::new(2.0, 0.1)), 0);
        assert_eq!(t.nearest(Vec2::new(1.0, 1.1)), c);
        assert!([a, b, d].iter().all(|&k| t.point(k).x.is_infinite()));
        assert!(t.point(c).x.is_finite());
    }
}
