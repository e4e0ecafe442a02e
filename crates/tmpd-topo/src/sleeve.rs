//! Hash-consed sleeves: exact homotopy keys for branching searches (Topo-A*).
//!
//! A [`TetherState`](crate::TetherState) keeps one sleeve as a stack. A graph search needs many
//! that share prefixes, so here every reduced sleeve is a node `(parent, triangle)` interned in an
//! arena: extending a path pushes or pops one triangle per crossed edge, and two search states
//! are in the same homotopy class (from the same root) exactly when they hold the same node id.

use crate::TopoError;
use crate::freespace::FreeSpace;
use std::collections::HashMap;
use std::sync::Arc;
use tmpd_geom::Vec2;

const NONE: u32 = u32::MAX;

/// An arena of interned reduced sleeves over one [`FreeSpace`].
#[derive(Debug)]
pub struct SleeveArena {
    space: Arc<FreeSpace>,
    nodes: Vec<(u32, u32)>,
    intern: HashMap<(u32, u32), u32>,
}

impl SleeveArena {
    /// An empty arena.
    pub fn new(space: Arc<FreeSpace>) -> Self {
        Self { space, nodes: Vec::new(), intern: HashMap::new() }
    }

    fn node(&mut self, parent: u32, tri: u32) -> u32 {
        let next = self.nodes.len() as u32;
        let id = *self.intern.entry((parent, tri)).or_insert(next);
        if id == next {
            self.nodes.push((parent, tri));
        }
        id
    }

    /// The sleeve of a path that has not moved from `p`.
    pub fn root(&mut self, p: Vec2) -> Result<u32, TopoError> {
        let t = self.space.locate(p)?;
        Ok(self.node(NONE, t))
    }

    /// The sleeve after moving in a straight line from `p` (inside sleeve `node`'s last triangle)
    /// to `q`.
    pub fn step(&mut self, node: u32, p: Vec2, q: Vec2) -> Result<u32, TopoError> {
        let space = self.space.clone();
        let mut cur = node;
        space.walk(p, q, self.nodes[node as usize].1, 0, &mut |_, to, _| {
            let parent = self.nodes[cur as usize].0;
            cur = if parent != NONE && self.nodes[parent as usize].1 == to { parent } else { self.node(cur, to) };
        })?;
        Ok(cur)
    }

    /// Number of distinct sleeves interned so far.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether nothing is interned.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
}
