//! One frame's triangle list, validated: edges, edge-face adjacency, boundary, one-rings.

use crate::disjoint::union;
use crate::error::TopologyError;

/// A triangle: three vertex ids, in the input's order (its orientation).
pub type Triangle = [usize; 3];

/// An edge: two vertex ids, the smaller first.
pub type Edge = [usize; 2];

/// The validated topology of a triangulated 2-manifold, with or without boundary.
///
/// Edges are numbered in lexicographic order of `(i, j)`, `i < j`, so the numbering
/// depends only on the triangle list. Construction checks, in this order: indices in
/// range, no repeated vertex in a face, no duplicate face, every edge in one or two
/// faces, and the faces around every vertex forming a single fan. Vertices that no face
/// uses are allowed (real scans have them) and listed by [`Self::unused_vertices`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SurfaceTopology {
    n_vertices: usize,
    faces: Vec<Triangle>,
    edges: Vec<Edge>,
    /// `face_edges[f][c]` is the edge opposite corner `c`: `(f[c+1], f[c+2])`.
    face_edges: Vec<[usize; 3]>,
    /// The one or two faces of each edge (`usize::MAX` where there is only one).
    edge_faces: Vec<[usize; 2]>,
    /// Compressed one-rings: neighbours of `i` are `ring[ring_start[i]..ring_start[i+1]]`,
    /// sorted increasingly, each with the id of the joining edge.
    ring_start: Vec<usize>,
    ring: Vec<(usize, usize)>,
    /// Compressed vertex-face incidence, in the same layout.
    vf_start: Vec<usize>,
    vf: Vec<usize>,
}

const NONE: usize = usize::MAX;

impl SurfaceTopology {
    /// Validates `faces` over `n_vertices` vertices and builds the adjacency.
    pub fn new(n_vertices: usize, faces: Vec<Triangle>) -> Result<Self, TopologyError> {
        if faces.is_empty() {
            return Err(TopologyError::NoFaces);
        }
        for (f, t) in faces.iter().enumerate() {
            if let Some(&index) = t.iter().find(|&&v| v >= n_vertices) {
                return Err(TopologyError::FaceIndexOutOfRange { face: f, index, n_vertices });
            }
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                return Err(TopologyError::RepeatedVertex { face: f, vertices: *t });
            }
        }
        check_duplicate_faces(&faces)?;

        // Half-edges (min, max, face, corner), sorted: equal edges become adjacent.
        let mut half: Vec<(usize, usize, usize, usize)> = Vec::with_capacity(3 * faces.len());
        for (f, t) in faces.iter().enumerate() {
            for c in 0..3 {
                let (a, b) = (t[(c + 1) % 3], t[(c + 2) % 3]);
                half.push((a.min(b), a.max(b), f, c));
            }
        }
        half.sort_unstable();

        let mut edges = Vec::with_capacity(half.len() / 2 + 1);
        let mut edge_faces = Vec::with_capacity(half.len() / 2 + 1);
        let mut face_edges = vec![[NONE; 3]; faces.len()];
        let mut start = 0;
        while start < half.len() {
            let (a, b) = (half[start].0, half[start].1);
            let mut end = start + 1;
            while end < half.len() && half[end].0 == a && half[end].1 == b {
                end += 1;
            }
            if end - start > 2 {
                let faces = half[start..end].iter().map(|h| h.2).collect();
                return Err(TopologyError::NonManifoldEdge { edge: [a, b], faces });
            }
            let e = edges.len();
            edges.push([a, b]);
            let mut ef = [NONE; 2];
            for (slot, h) in half[start..end].iter().enumerate() {
                ef[slot] = h.2;
                face_edges[h.2][h.3] = e;
            }
            edge_faces.push(ef);
            start = end;
        }

        let (ring_start, ring) = one_rings(n_vertices, &edges);
        let (vf_start, vf) = vertex_faces(n_vertices, &faces);
        let topo = Self { n_vertices, faces, edges, face_edges, edge_faces, ring_start, ring, vf_start, vf };
        topo.check_vertex_fans()?;
        Ok(topo)
    }

    /// Number of vertices `V` (unused ones included).
    pub fn n_vertices(&self) -> usize {
        self.n_vertices
    }

    /// Number of edges `E`.
    pub fn n_edges(&self) -> usize {
        self.edges.len()
    }

    /// Number of faces `F`.
    pub fn n_faces(&self) -> usize {
        self.faces.len()
    }

    /// The triangles, in input order.
    pub fn faces(&self) -> &[Triangle] {
        &self.faces
    }

    /// The edges `[i, j]`, `i < j`, in lexicographic order.
    pub fn edges(&self) -> &[Edge] {
        &self.edges
    }

    /// The id of edge `{i, j}`, if it exists (binary search in the one-ring of `i`).
    pub fn edge_id(&self, i: usize, j: usize) -> Option<usize> {
        let ring = self.neighbours_with_edges(i);
        ring.binary_search_by_key(&j, |&(n, _)| n).ok().map(|p| ring[p].1)
    }

    /// The edge opposite corner `c` of face `f`, joining `f[c+1]` and `f[c+2]`.
    pub fn face_edges(&self, f: usize) -> [usize; 3] {
        self.face_edges[f]
    }

    /// The one or two faces containing edge `e`.
    pub fn edge_faces(&self, e: usize) -> impl Iterator<Item = usize> + '_ {
        self.edge_faces[e].iter().copied().filter(|&f| f != NONE)
    }

    /// Whether edge `e` lies on the boundary (it has a single face).
    pub fn is_boundary_edge(&self, e: usize) -> bool {
        self.edge_faces[e][1] == NONE
    }

    /// Ids of the boundary edges, increasing.
    pub fn boundary_edges(&self) -> Vec<usize> {
        (0..self.n_edges()).filter(|&e| self.is_boundary_edge(e)).collect()
    }

    /// Ids of the vertices on a boundary edge, increasing.
    pub fn boundary_vertices(&self) -> Vec<usize> {
        let mut on = vec![false; self.n_vertices];
        for e in self.boundary_edges() {
            on[self.edges[e][0]] = true;
            on[self.edges[e][1]] = true;
        }
        (0..self.n_vertices).filter(|&v| on[v]).collect()
    }

    /// The neighbours of vertex `i`, increasing.
    pub fn neighbours(&self, i: usize) -> impl ExactSizeIterator<Item = usize> + '_ {
        self.neighbours_with_edges(i).iter().map(|&(j, _)| j)
    }

    /// The neighbours of vertex `i`, increasing, each with the id of the joining edge.
    pub fn neighbours_with_edges(&self, i: usize) -> &[(usize, usize)] {
        &self.ring[self.ring_start[i]..self.ring_start[i + 1]]
    }

    /// The faces containing vertex `i`, increasing.
    pub fn vertex_faces(&self, i: usize) -> &[usize] {
        &self.vf[self.vf_start[i]..self.vf_start[i + 1]]
    }

    /// Vertices that no face uses (a diagnostic: they have no edges and no measure).
    pub fn unused_vertices(&self) -> Vec<usize> {
        (0..self.n_vertices).filter(|&v| self.vertex_faces(v).is_empty()).collect()
    }

    /// Whether the orientations of adjacent faces agree on every interior edge.
    pub fn is_consistently_oriented(&self) -> bool {
        (0..self.n_edges()).all(|e| {
            let [f, g] = self.edge_faces[e];
            g == NONE || self.traverses(f, self.edges[e]) != self.traverses(g, self.edges[e])
        })
    }

    /// Whether face `f` runs along edge `[a, b]` from `a` to `b`.
    pub(crate) fn traverses(&self, f: usize, [a, b]: Edge) -> bool {
        let t = self.faces[f];
        (0..3).any(|c| t[c] == a && t[(c + 1) % 3] == b)
    }

    /// The faces around every vertex must form a single fan: the link of `v` (one
    /// edge between the two other corners of each face) must be connected.
    fn check_vertex_fans(&self) -> Result<(), TopologyError> {
        // Union-find over the link's vertices (the one-ring, by position in it).
        let mut parent: Vec<usize> = Vec::new();
        for v in 0..self.n_vertices {
            let faces = self.vertex_faces(v);
            if faces.len() < 2 {
                continue;
            }
            let ring = self.neighbours_with_edges(v);
            let local = |u: usize| ring.binary_search_by_key(&u, |&(n, _)| n).unwrap_or(0);
            parent.clear();
            parent.extend(0..ring.len());
            let mut components = ring.len();
            for &f in faces {
                let t = self.faces[f];
                let c = t.iter().position(|&u| u == v).unwrap_or(0);
                let (a, b) = (local(t[(c + 1) % 3]), local(t[(c + 2) % 3]));
                if union(&mut parent, a, b) {
                    components -= 1;
                }
            }
            if components > 1 {
                return Err(TopologyError::NonManifoldVertex { vertex: v, fans: components });
            }
        }
        Ok(())
    }
}

fn check_duplicate_faces(faces: &[Triangle]) -> Result<(), TopologyError> {
    let mut keyed: Vec<([usize; 3], usize)> = faces
        .iter()
        .enumerate()
        .map(|(f, t)| {
            let mut s = *t;
            s.sort_unstable();
            (s, f)
        })
        .collect();
    keyed.sort_unstable();
    for w in keyed.windows(2) {
        if w[0].0 == w[1].0 {
            return Err(TopologyError::DuplicateFace {
                first: w[0].1.min(w[1].1),
                second: w[0].1.max(w[1].1),
                vertices: w[0].0,
            });
        }
    }
    Ok(())
}

/// CSR one-rings from the sorted edge list: each vertex's neighbours come out sorted.
fn one_rings(n: usize, edges: &[Edge]) -> (Vec<usize>, Vec<(usize, usize)>) {
    let mut start = vec![0usize; n + 1];
    for &[a, b] in edges {
        start[a + 1] += 1;
        start[b + 1] += 1;
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut ring = vec![(0, 0); start[n]];
    for (e, &[a, b]) in edges.iter().enumerate() {
        ring[fill[a]] = (b, e);
        fill[a] += 1;
        ring[fill[b]] = (a, e);
        fill[b] += 1;
    }
    for i in 0..n {
        ring[start[i]..start[i + 1]].sort_unstable();
    }
    (start, ring)
}

fn vertex_faces(n: usize, faces: &[Triangle]) -> (Vec<usize>, Vec<usize>) {
    let mut start = vec![0usize; n + 1];
    for t in faces {
        for &v in t {
            start[v + 1] += 1;
        }
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut vf = vec![0; start[n]];
    for (f, t) in faces.iter().enumerate() {
        for &v in t {
            vf[fill[v]] = f;
            fill[v] += 1;
        }
    }
    (start, vf)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tetrahedron() -> Vec<Triangle> {
        vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]]
    }

    #[test]
    fn tetrahedron_counts_and_adjacency() {
        let t = SurfaceTopology::new(4, tetrahedron()).unwrap();
        assert_eq!((t.n_vertices(), t.n_edges(), t.n_faces()), (4, 6, 4));
        assert_eq!(t.edges(), &[[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]);
        assert!(t.boundary_edges().is_empty());
        assert!(t.is_consistently_oriented());
        assert_eq!(t.neighbours(2).collect::<Vec<_>>(), vec![0, 1, 3]);
        assert_eq!(t.edge_id(3, 1), Some(4));
        assert_eq!(t.edge_id(3, 3), None);
        for f in 0..4 {
            let tri = t.faces()[f];
            for (c, &e) in t.face_edges(f).iter().enumerate() {
                let (a, b) = (tri[(c + 1) % 3], tri[(c + 2) % 3]);
                assert_eq!(t.edges()[e], [a.min(b), a.max(b)]);
                assert!(t.edge_faces(e).any(|g| g == f));
            }
        }
    }

    #[test]
    fn open_fan_has_boundary() {
        // Two triangles sharing edge (1,2): 5 edges, 4 on the boundary.
        let t = SurfaceTopology::new(5, vec![[0, 1, 2], [2, 1, 3]]).unwrap();
        assert_eq!(t.boundary_edges().len(), 4);
        assert_eq!(t.boundary_vertices(), vec![0, 1, 2, 3]);
        assert_eq!(t.unused_vertices(), vec![4]);
        assert!(t.is_consistently_oriented());
        let flipped = SurfaceTopology::new(4, vec![[0, 1, 2], [1, 2, 3]]).unwrap();
        assert!(!flipped.is_consistently_oriented());
    }

    #[test]
    fn each_invalid_input_is_named() {
        use TopologyError::*;
        assert_eq!(
            SurfaceTopology::new(3, vec![[0, 1, 3]]),
            Err(FaceIndexOutOfRange { face: 0, index: 3, n_vertices: 3 })
        );
        assert_eq!(
            SurfaceTopology::new(3, vec![[0, 1, 2], [0, 1, 1]]),
            Err(RepeatedVertex { face: 1, vertices: [0, 1, 1] })
        );
        assert_eq!(
            SurfaceTopology::new(4, vec![[0, 1, 2], [1, 2, 3], [2, 0, 1]]),
            Err(DuplicateFace { first: 0, second: 2, vertices: [0, 1, 2] })
        );
        assert_eq!(
            SurfaceTopology::new(5, vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]]),
            Err(NonManifoldEdge { edge: [0, 1], faces: vec![0, 1, 2] })
        );
        // Two triangles touching at vertex 0 only: a bow tie.
        assert_eq!(SurfaceTopology::new(5, vec![[0, 1, 2], [0, 3, 4]]), Err(NonManifoldVertex { vertex: 0, fans: 2 }));
        assert_eq!(SurfaceTopology::new(3, vec![]), Err(NoFaces));
    }
}
