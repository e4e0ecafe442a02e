//! How paths are grouped into homotopy classes: the exact key, or the paper's winding-vector rule.
//! One setting for every consumer (Topo-A*'s closed set, TMPD's back-end).

use serde::{Deserialize, Serialize};

/// How homotopy classes are told apart.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ClassKey {
    /// The exact homotopy key ([`crate::HomotopyKey`]; in graph searches its interned form,
    /// [`crate::SleeveArena`]).
    #[default]
    Exact,
    /// The paper's approximate rule on winding vectors: within `tolerance` in every component
    /// ([`same_winding_class`]; the reference code's back-end uses 0.3), or, where a search needs a
    /// hashable key, the vector rounded to multiples of `tolerance` ([`winding_cell`]; the reference
    /// Topo-A* uses 0.1). The winding vector is abelian and cannot separate every class.
    Winding {
        /// Component-wise tolerance.
        tolerance: f64,
    },
}

/// The paper's class test: two winding vectors are one class when they differ by less than
/// `tolerance` in every component.
pub fn same_winding_class(a: &[f64], b: &[f64], tolerance: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < tolerance)
}

/// A winding vector rounded to multiples of `tolerance`: a hashable approximate class.
pub fn winding_cell(w: &[f64], tolerance: f64) -> Box<[i32]> {
    w.iter().map(|x| (x / tolerance).round() as i32).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn winding_rules() {
        assert!(same_winding_class(&[0.1, 1.0], &[0.3, 0.9], 0.3));
        assert!(!same_winding_class(&[0.1], &[0.5], 0.3) && !same_winding_class(&[0.1], &[0.1, 0.0], 0.3));
        assert_eq!(&*winding_cell(&[0.14, -0.26, 1.0], 0.1), &[1, -3, 10]);
    }
}
