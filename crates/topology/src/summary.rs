//! Global topological invariants of a surface: components, Euler characteristic, genus.

use crate::disjoint::{find, union};
use crate::surface::SurfaceTopology;

/// Invariants of a validated surface (vertices that no face uses are left out).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopologySummary {
    /// Vertices used by at least one face.
    pub used_vertices: usize,
    /// Edges `E`.
    pub edges: usize,
    /// Faces `F`.
    pub faces: usize,
    /// Boundary edges (in one face only).
    pub boundary_edges: usize,
    /// Closed boundary curves.
    pub boundary_loops: usize,
    /// Connected components of the faces.
    pub components: usize,
    /// `V - E + F` over used vertices.
    pub euler_characteristic: i64,
    /// Whether faces can be oriented consistently (each component).
    pub orientable: bool,
    /// Whether the given orientation is already consistent.
    pub consistently_oriented: bool,
    /// Total genus `sum_c (2 - chi_c - b_c) / 2`, for orientable surfaces.
    pub genus: Option<i64>,
}

impl TopologySummary {
    /// Whether the surface has no boundary.
    pub fn is_closed(&self) -> bool {
        self.boundary_edges == 0
    }
}

impl SurfaceTopology {
    /// Components, Euler characteristic, boundary loops, orientability and genus.
    pub fn summary(&self) -> TopologySummary {
        let n = self.n_vertices();
        // Components of faces, through shared vertices.
        let mut parent: Vec<usize> = (0..n).collect();
        for t in self.faces() {
            for c in 1..3 {
                union(&mut parent, t[0], t[c]);
            }
        }
        let used: Vec<usize> = (0..n).filter(|&v| !self.vertex_faces(v).is_empty()).collect();
        let mut component_of = vec![usize::MAX; n];
        let mut roots = Vec::new();
        for &v in &used {
            let r = find(&mut parent, v);
            if component_of[r] == usize::MAX {
                component_of[r] = roots.len();
                roots.push(r);
            }
        }
        let nc = roots.len();
        let comp = |parent: &mut Vec<usize>, v: usize| component_of[find(parent, v)];
        let mut chi = vec![0i64; nc];
        for &v in &used {
            chi[comp(&mut parent, v)] += 1;
        }
        for e in self.edges() {
            chi[comp(&mut parent, e[0])] -= 1;
        }
        for t in self.faces() {
            chi[comp(&mut parent, t[0])] += 1;
        }

        // Boundary loops: components of the boundary-edge graph (each boundary vertex
        // of a manifold has exactly two boundary edges).
        let boundary = self.boundary_edges();
        let mut bparent: Vec<usize> = (0..n).collect();
        for &e in &boundary {
            let [a, b] = self.edges()[e];
            union(&mut bparent, a, b);
        }
        let mut loops = vec![0i64; nc];
        let mut seen = vec![false; n];
        for v in self.boundary_vertices() {
            let r = find(&mut bparent, v);
            if !seen[r] {
                seen[r] = true;
                loops[comp(&mut parent, v)] += 1;
            }
        }

        let orientable = self.orient_faces().is_some();
        let genus = orientable.then(|| (0..nc).map(|c| (2 - chi[c] - loops[c]) / 2).sum());
        TopologySummary {
            used_vertices: used.len(),
            edges: self.n_edges(),
            faces: self.n_faces(),
            boundary_edges: boundary.len(),
            boundary_loops: loops.iter().sum::<i64>() as usize,
            components: nc,
            euler_characteristic: chi.iter().sum(),
            orientable,
            consistently_oriented: self.is_consistently_oriented(),
            genus,
        }
    }

    /// A consistent orientation: per face, whether to flip it; `None` when the surface
    /// is not orientable (breadth-first propagation across interior edges).
    pub fn orient_faces(&self) -> Option<Vec<bool>> {
        let nf = self.n_faces();
        let mut flip: Vec<Option<bool>> = vec![None; nf];
        let mut queue = std::collections::VecDeque::new();
        for seed in 0..nf {
            if flip[seed].is_some() {
                continue;
            }
            flip[seed] = Some(false);
            queue.push_back(seed);
            while let Some(f) = queue.pop_front() {
                let ff = flip[f]?;
                for e in self.face_edges(f) {
                    let edge = self.edges()[e];
                    for g in self.edge_faces(e).filter(|&g| g != f) {
                        // Same traversal direction means opposite orientation.
                        let want = ff ^ (self.traverses(f, edge) == self.traverses(g, edge));
                        match flip[g] {
                            None => {
                                flip[g] = Some(want);
                                queue.push_back(g);
                            }
                            Some(have) if have != want => return None,
                            Some(_) => {}
                        }
                    }
                }
            }
        }
        flip.into_iter().collect()
    }
}

#[cfg(test)]
mod tests {
    use crate::SurfaceTopology;

    /// A torus as an `n x m` grid with periodic identification.
    fn torus(n: usize, m: usize) -> SurfaceTopology {
        let id = |i: usize, j: usize| (i % n) * m + (j % m);
        let mut f = Vec::new();
        for i in 0..n {
            for j in 0..m {
                f.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                f.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        SurfaceTopology::new(n * m, f).unwrap()
    }

    #[test]
    fn torus_has_genus_one() {
        let s = torus(4, 5).summary();
        assert_eq!(s.euler_characteristic, 0);
        assert_eq!(s.genus, Some(1));
        assert_eq!(s.components, 1);
        assert!(s.is_closed() && s.orientable && s.consistently_oriented);
    }

    #[test]
    fn disc_and_two_components() {
        // A square split in two, plus a separate triangle.
        let s = SurfaceTopology::new(7, vec![[0, 1, 2], [0, 2, 3], [4, 5, 6]]).unwrap();
        let m = s.summary();
        assert_eq!(m.components, 2);
        assert_eq!(m.boundary_loops, 2);
        assert_eq!(m.euler_characteristic, 2);
        assert_eq!(m.genus, Some(0));
    }

    #[test]
    fn moebius_strip_is_not_orientable() {
        // A strip of 5 quads (3 x 2 grid of vertices... closed with a half twist).
        let n = 5;
        let top = |i: usize| i % n;
        let bot = |i: usize| n + i % n;
        let mut f = Vec::new();
        for i in 0..n {
            if i + 1 < n {
                f.push([top(i), bot(i), bot(i + 1)]);
                f.push([top(i), bot(i + 1), top(i + 1)]);
            } else {
                // Glue the last column to the first with top and bottom swapped.
                f.push([top(i), bot(i), top(0)]);
                f.push([top(i), top(0), bot(0)]);
            }
        }
        let s = SurfaceTopology::new(2 * n, f).unwrap();
        let m = s.summary();
        assert!(!m.orientable);
        assert_eq!(m.genus, None);
        assert_eq!(m.boundary_loops, 1);
    }
}
