//! Vertex renumberings: a permutation of the vertex ids and the same mesh relabelled.
//!
//! Every pass over a mesh's one-rings (an operator's assembly, a product with it, a
//! gather of neighbour positions) reads memory at the neighbours' ids, so its speed at
//! scale depends on how far apart neighbours are numbered. [`Renumbering::locality`]
//! gives an order with near neighbours (reverse Cuthill-McKee, sprs) where it is much
//! closer than the input's; [`SurfaceTopology::renumbered`] relabels a mesh by it.

use crate::{SurfaceTopology, TopologyError};
use sprs::linalg::ordering::{cuthill_mckee_custom, order::Reversed, start::Strategy};
use sprs::{CsMatI, CsMatViewI, SpIndex};

/// A permutation of `V` vertex ids: vertex `old` of the input is vertex `new_of_old[old]`
/// of the renumbered mesh, and `old_of_new` is its inverse.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Renumbering {
    old_of_new: Vec<usize>,
    new_of_old: Vec<usize>,
}

impl Renumbering {
    /// The renumbering with `old_of_new[new] = old`, or `None` if that is not a
    /// permutation of `0..old_of_new.len()`.
    pub fn from_old_of_new(old_of_new: Vec<usize>) -> Option<Self> {
        let mut new_of_old = vec![usize::MAX; old_of_new.len()];
        for (new, &old) in old_of_new.iter().enumerate() {
            if *new_of_old.get(old)? != usize::MAX {
                return None;
            }
            new_of_old[old] = new;
        }
        Some(Self { old_of_new, new_of_old })
    }

    /// Reverse Cuthill-McKee order of `surface`'s vertex graph (each component from its
    /// lowest unvisited id, vertices of no face in id order among them), kept only if
    /// its mean edge span `|new_i - new_j|` is at most half the input's: an order that
    /// is already local stays as it is (`None`). An icosphere's subdivision numbering
    /// spans a quarter of its vertices (2,632 of 10,242) and this order 89; the
    /// horse-gallop capture's 136 and 101 (kept as it is).
    ///
    /// ```
    /// use spacetime_topology::{Renumbering, SurfaceTopology};
    /// // A strip of 2 n triangles with its vertices numbered far apart: 0, 2, 4, ...
    /// // along one side and 1, 3, 5, ... back along the other.
    /// let n = 50;
    /// let (top, bottom) = (|i: usize| 2 * i, |i: usize| 2 * (n - i) + 1);
    /// let faces = (0..n).flat_map(|i| [[top(i), bottom(i), top(i + 1)], [top(i + 1), bottom(i), bottom(i + 1)]]).collect();
    /// let strip = SurfaceTopology::new(2 * n + 2, faces).unwrap();
    /// let order = Renumbering::locality(&strip).expect("the numbering is far from local");
    /// assert!(order.mean_edge_span(&strip) < 0.25 * Renumbering::identity_edge_span(&strip));
    /// ```
    pub fn locality(surface: &SurfaceTopology) -> Option<Self> {
        let order = Self::reverse_cuthill_mckee(surface);
        let (before, after) = (Self::identity_edge_span(surface), order.mean_edge_span(surface));
        (after <= 0.5 * before).then_some(order)
    }

    /// Reverse Cuthill-McKee order of `surface`'s vertex graph, in time linear in its
    /// size (sprs's breadth-first sweeps, each component started from its lowest
    /// unvisited vertex: sprs's pseudo-peripheral start costs `O(V)` per component,
    /// quadratic on a triangle soup).
    pub fn reverse_cuthill_mckee(surface: &SurfaceTopology) -> Self {
        let v = surface.n_vertices();
        let mut indptr = Vec::with_capacity(v + 1);
        let mut indices = Vec::with_capacity(2 * surface.n_edges());
        indptr.push(0);
        for i in 0..v {
            indices.extend(surface.neighbours(i));
            indptr.push(indices.len());
        }
        let data = vec![true; indices.len()];
        // One-rings are sorted and symmetric: a valid CSR pattern.
        let graph: CsMatI<bool, usize> = CsMatI::new((v, v), indptr, indices, data);
        let ordering = cuthill_mckee_custom(graph.view(), LowestUnvisited(0), Reversed::new());
        Self::from_old_of_new(ordering.perm.vec()).expect("Cuthill-McKee visits every vertex once")
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.old_of_new.len()
    }

    /// Whether there are no vertices.
    pub fn is_empty(&self) -> bool {
        self.old_of_new.is_empty()
    }

    /// The new id of input vertex `old`.
    pub fn new_id(&self, old: usize) -> usize {
        self.new_of_old[old]
    }

    /// The input id of renumbered vertex `new`.
    pub fn old_id(&self, new: usize) -> usize {
        self.old_of_new[new]
    }

    /// `values` (one per input vertex) in the new order: `out[new] = values[old]`.
    pub fn forward<T: Clone>(&self, values: &[T]) -> Vec<T> {
        assert_eq!(values.len(), self.len(), "one value per vertex");
        self.old_of_new.iter().map(|&old| values[old].clone()).collect()
    }

    /// `values` (one per renumbered vertex) back in the input's order: `out[old] = values[new]`.
    pub fn back<T: Clone>(&self, values: &[T]) -> Vec<T> {
        assert_eq!(values.len(), self.len(), "one value per vertex");
        self.new_of_old.iter().map(|&new| values[new].clone()).collect()
    }

    /// Mean `|new_i - new_j|` over `surface`'s edges (0 without edges).
    pub fn mean_edge_span(&self, surface: &SurfaceTopology) -> f64 {
        edge_span(surface, |i| self.new_of_old[i])
    }

    /// Mean `|i - j|` over `surface`'s edges in its own numbering.
    pub fn identity_edge_span(surface: &SurfaceTopology) -> f64 {
        edge_span(surface, |i| i)
    }
}

fn edge_span(surface: &SurfaceTopology, id: impl Fn(usize) -> usize) -> f64 {
    let edges = surface.edges();
    let total: f64 = edges.iter().map(|&[i, j]| id(i).abs_diff(id(j)) as f64).sum();
    if edges.is_empty() {
        0.0
    } else {
        total / edges.len() as f64
    }
}

/// Starts each Cuthill-McKee component at the lowest unvisited vertex; the cursor only
/// moves forward, so all starts together cost `O(V)`.
struct LowestUnvisited(usize);

impl<N: PartialEq, I: SpIndex, Iptr: SpIndex> Strategy<N, I, Iptr> for LowestUnvisited {
    fn find_start_vertex(&mut self, visited: &[bool], _: &[usize], _: &CsMatViewI<N, I, Iptr>) -> usize {
        while visited[self.0] {
            self.0 += 1;
        }
        self.0
    }
}

impl SurfaceTopology {
    /// The same surface with vertex `old` renamed `order.new_id(old)`: the faces in
    /// their order, each with its corners in their order (the same orientation).
    ///
    /// # Errors
    ///
    /// [`TopologyError::RenumberingSize`] if `order` has another vertex count; a valid
    /// surface renumbered is valid.
    pub fn renumbered(&self, order: &Renumbering) -> Result<Self, TopologyError> {
        if order.len() != self.n_vertices() {
            return Err(TopologyError::RenumberingSize { got: order.len(), n_vertices: self.n_vertices() });
        }
        let faces = self.faces().iter().map(|t| t.map(|i| order.new_id(i))).collect();
        SurfaceTopology::new(self.n_vertices(), faces)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed `m x n` torus grid, vertices numbered column by column with a stride
    /// (`id = (i * n + j) * s mod V`, `s` coprime to `V`): neighbours far apart.
    fn scrambled_torus(m: usize, n: usize, stride: usize) -> SurfaceTopology {
        let v = m * n;
        let id = |i: usize, j: usize| ((i % m) * n + (j % n)) * stride % v;
        let faces = (0..m)
            .flat_map(|i| {
                (0..n).flat_map(move |j| {
                    [[id(i, j), id(i + 1, j), id(i, j + 1)], [id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]]
                })
            })
            .collect();
        SurfaceTopology::new(v, faces).unwrap()
    }

    #[test]
    fn a_renumbered_surface_is_the_same_surface_relabelled() {
        let s = scrambled_torus(12, 9, 37);
        let order = Renumbering::reverse_cuthill_mckee(&s);
        let r = s.renumbered(&order).unwrap();
        assert_eq!(r.n_faces(), s.n_faces());
        assert_eq!(r.n_edges(), s.n_edges());
        for (f, (a, b)) in s.faces().iter().zip(r.faces()).enumerate() {
            assert_eq!(a.map(|i| order.new_id(i)), *b, "face {f}: same corners, same order");
        }
        for i in 0..s.n_vertices() {
            let mut mapped: Vec<usize> = s.neighbours(i).map(|j| order.new_id(j)).collect();
            mapped.sort_unstable();
            assert_eq!(r.neighbours(order.new_id(i)).collect::<Vec<_>>(), mapped, "vertex {i}");
            assert_eq!(order.old_id(order.new_id(i)), i);
        }
        assert_eq!(
            order.back(&order.forward(&(0..s.n_vertices()).collect::<Vec<_>>())),
            (0..s.n_vertices()).collect::<Vec<_>>()
        );
        assert_eq!(order.forward(&(0..s.n_vertices()).collect::<Vec<_>>())[5], order.old_id(5));
    }

    /// On a scrambled torus the order brings neighbours close: every edge spans at most
    /// twice the grid's shorter side (its breadth-first levels are at most that wide),
    /// where the scrambled numbering spans a third of the vertices on average.
    #[test]
    fn reverse_cuthill_mckee_brings_neighbours_close() {
        let (m, n) = (30, 8);
        let s = scrambled_torus(m, n, 71);
        let before = Renumbering::identity_edge_span(&s);
        assert!(before > 0.2 * (m * n) as f64, "the fixture is scrambled: {before}");
        let order = Renumbering::locality(&s).expect("far from local");
        let widest = s.edges().iter().map(|&[i, j]| order.new_id(i).abs_diff(order.new_id(j))).max().unwrap();
        assert!(widest <= 4 * n, "bandwidth {widest}");
        let after = order.mean_edge_span(&s);
        assert!(after < 0.2 * before, "{after} against {before}");
    }

    /// An order that is already local is kept: the unscrambled torus.
    #[test]
    fn a_local_order_is_kept() {
        assert_eq!(Renumbering::locality(&scrambled_torus(30, 8, 1)), None);
    }

    /// Several components and vertices of no face: each visited once, in linear time
    /// (a soup of 20,000 triangles and 10,000 unused vertices).
    #[test]
    fn components_and_unused_vertices_are_each_numbered_once() {
        let t = 20_000;
        let faces: Vec<[usize; 3]> = (0..t).map(|f| [3 * f + 2, 3 * f, 3 * f + 1]).collect();
        let soup = SurfaceTopology::new(3 * t + 10_000, faces).unwrap();
        let start = std::time::Instant::now();
        let order = Renumbering::reverse_cuthill_mckee(&soup);
        assert!(start.elapsed().as_secs_f64() < 1.0, "{:?}", start.elapsed());
        let mut seen = vec![false; soup.n_vertices()];
        for new in 0..order.len() {
            assert!(!std::mem::replace(&mut seen[order.old_id(new)], true));
        }
        let r = soup.renumbered(&order).unwrap();
        assert_eq!(r.unused_vertices().len(), 10_000);
    }

    #[test]
    fn only_permutations_are_renumberings() {
        assert!(Renumbering::from_old_of_new(vec![2, 0, 1]).is_some());
        assert!(Renumbering::from_old_of_new(vec![2, 0, 2]).is_none());
        assert!(Renumbering::from_old_of_new(vec![3, 0, 1]).is_none());
        let s = scrambled_torus(4, 4, 1);
        let short = Renumbering::from_old_of_new(vec![0, 1]).unwrap();
        assert!(matches!(s.renumbered(&short), Err(TopologyError::RenumberingSize { got: 2, n_vertices: 16 })));
    }
}
