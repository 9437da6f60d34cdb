//! Disjoint sets (union-find) over `0..n`, as a parent array: the components of the
//! surface's faces, of a vertex's fan, of a matrix's graph.
//!
//! ```
//! use spacetime_topology::disjoint::{find, union};
//! let mut parent: Vec<usize> = (0..4).collect();
//! assert!(union(&mut parent, 0, 1) && union(&mut parent, 2, 3) && !union(&mut parent, 1, 0));
//! assert_eq!(find(&mut parent, 0), find(&mut parent, 1));
//! assert_ne!(find(&mut parent, 1), find(&mut parent, 2));
//! ```

/// The root of `x`'s set, halving the path to it on the way.
pub fn find(parent: &mut [usize], mut x: usize) -> usize {
    while parent[x] != x {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    x
}

/// Joins the sets of `a` and `b` (the root of `a`'s under `b`'s); whether they were
/// two.
pub fn union(parent: &mut [usize], a: usize, b: usize) -> bool {
    let (ra, rb) = (find(parent, a), find(parent, b));
    parent[ra] = rb;
    ra != rb
}
