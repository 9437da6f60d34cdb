//! Property tests: random valid surfaces (grids on a plane, a cylinder or a torus, with
//! random relabelling and random face flips) and the invariants the complex must keep.

use proptest::prelude::*;
use spacetime_topology::{SequenceComplex, SurfaceTopology, TopologyError};

/// An `n x m` grid of quads split into triangles, periodic in `i` and/or `j`.
fn grid(n: usize, m: usize, wrap_i: bool, wrap_j: bool) -> (usize, Vec<[usize; 3]>) {
    let (rows, cols) = (if wrap_i { n } else { n + 1 }, if wrap_j { m } else { m + 1 });
    let id = |i: usize, j: usize| (i % rows) * cols + (j % cols);
    let mut f = Vec::new();
    for i in 0..n {
        for j in 0..m {
            f.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            f.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    (rows * cols, f)
}

prop_compose! {
    fn surface()(n in 3usize..7, m in 3usize..7, wi in any::<bool>(), wj in any::<bool>(),
                 seed in any::<u64>())
                -> (usize, Vec<[usize; 3]>, bool, bool) {
        let (v, mut f) = grid(n, m, wi, wj);
        // Deterministic shuffle of vertex ids, face order and face orientation.
        let mut bytes = [0u8; 32];
        bytes[..8].copy_from_slice(&seed.to_le_bytes());
        let mut rng = proptest::test_runner::TestRng::from_seed(proptest::test_runner::RngAlgorithm::ChaCha, &bytes);
        let mut perm: Vec<usize> = (0..v).collect();
        for i in (1..v).rev() { perm.swap(i, rng.random_range(0..=i)); }
        for t in f.iter_mut() {
            *t = [perm[t[0]], perm[t[1]], perm[t[2]]];
            if rng.random::<bool>() { t.swap(0, 1); }
        }
        for i in (1..f.len()).rev() { f.swap(i, rng.random_range(0..=i)); }
        (v, f, wi, wj)
    }
}

proptest! {
    #[test]
    fn counts_and_invariants((v, f, wi, wj) in surface(), k in 1usize..5) {
        let s = SurfaceTopology::new(v, f.clone()).unwrap();
        let sum = s.summary();
        // Closed surfaces have 3F = 2E; every boundary edge has one face.
        let incidences: usize = (0..s.n_edges()).map(|e| s.edge_faces(e).count()).sum();
        prop_assert_eq!(incidences, 3 * s.n_faces());
        prop_assert_eq!(sum.is_closed(), wi && wj);
        // plane: chi = 1; cylinder and torus: chi = 0.
        prop_assert_eq!(sum.euler_characteristic, if !wi && !wj { 1 } else { 0 });
        prop_assert_eq!(sum.boundary_loops, if wi && wj { 0 } else if wi || wj { 2 } else { 1 });
        prop_assert_eq!(sum.genus, Some(if wi && wj { 1 } else { 0 }));
        prop_assert!(sum.orientable);
        // Edges are sorted, unique, and each one-ring is sorted with valid edge ids.
        prop_assert!(s.edges().windows(2).all(|w| w[0] < w[1]));
        for i in 0..v {
            for &(j, e) in s.neighbours_with_edges(i) {
                prop_assert_eq!(s.edges()[e], [i.min(j), i.max(j)]);
                prop_assert_eq!(s.edge_id(j, i), Some(e));
            }
        }
        // The complex: its Euler characteristic is the surface's, d0 kills constants.
        let c = SequenceComplex::new(s, k).unwrap();
        let counts = c.counts();
        prop_assert_eq!(counts.euler_characteristic(), sum.euler_characteristic);
        let d0 = c.d0();
        prop_assert_eq!(d0.shape(), (counts.edges(), counts.vertices));
        let ones = vec![1.0; counts.vertices];
        let d1: Vec<f64> = d0.outer_iterator().map(|r| r.dot(&ones[..])).collect();
        prop_assert!(d1.iter().all(|&x| x == 0.0));
        // Global ids round-trip.
        for g in [0, counts.vertices / 2, counts.vertices - 1] {
            let (kk, i) = c.vertex_frame(g);
            prop_assert_eq!(c.vertex(kk, i), g);
        }
    }

    #[test]
    fn a_third_face_on_an_edge_is_refused((v, mut f, _, _) in surface(), pick in any::<prop::sample::Index>()) {
        let s = SurfaceTopology::new(v, f.clone()).unwrap();
        let interior: Vec<usize> = (0..s.n_edges()).filter(|&e| !s.is_boundary_edge(e)).collect();
        let [a, b] = s.edges()[interior[pick.index(interior.len())]];
        f.push([a, b, v]);
        let err = SurfaceTopology::new(v + 1, f).unwrap_err();
        let is_non_manifold_edge = matches!(err, TopologyError::NonManifoldEdge { edge, ref faces }
            if edge == [a, b] && faces.len() == 3);
        prop_assert!(is_non_manifold_edge, "{:?}", err);
    }
}
