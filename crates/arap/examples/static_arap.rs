//! Static ARAP on a mesh with handles from a file, beside libigl's `arap` (run by
//! `cargo xtask peers`):
//!
//! ```text
//! cargo run --release -p spacetime-arap --example static_arap -- MESH handles.txt [--iterations N] [--compare igl_result.txt] [--reference double_result.txt]
//! ```
//!
//! `handles.txt` holds `vertex x y z` per line. Prints one JSON line: the median time per
//! iteration (5 runs; set-up excluded, as libigl's `arap_precomputation` is), our energy,
//! and with `--compare` (and `--reference`) the energy at the other result (its
//! rotations fitted) and the largest vertex distance between the two results over the
//! bounding-box diagonal.

use nalgebra::Vector3;
use spacetime_arap::{StaticOptions, StaticProblem};
use spacetime_geometry::bounding_box;
use spacetime_io::{read_mesh, Polygons};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |flag: &str| args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1)).cloned();
    let mesh = read_mesh(std::path::Path::new(&args[0]), Polygons::Refuse).unwrap_or_else(|e| panic!("{e}")).mesh;
    let (surface, rest) = (mesh.surface().clone(), mesh.positions().to_vec());
    let mut targets = vec![None; rest.len()];
    for line in std::fs::read_to_string(&args[1]).expect("handles file").lines() {
        let f: Vec<f64> = line.split_whitespace().map(|x| x.parse().expect("number")).collect();
        targets[f[0] as usize] = Some(Vector3::new(f[1], f[2], f[3]));
    }
    let iterations: usize = value("--iterations").map_or(10, |s| s.parse().expect("count"));
    let problem = StaticProblem::new(&surface, &rest, &targets, 0.0).unwrap_or_else(|e| panic!("{e}"));
    let options = StaticOptions { max_iterations: iterations, tolerance: 0.0 };
    let mut times = Vec::new();
    let mut result = None;
    for _ in 0..5 {
        let t = Instant::now();
        let r = problem.run(&rest, &options).unwrap_or_else(|e| panic!("{e}"));
        times.push(t.elapsed().as_secs_f64() / iterations as f64);
        result = Some(r);
    }
    times.sort_by(f64::total_cmp);
    let ours = result.expect("ran");
    let energy = problem.energy_at(&ours.positions);
    let mut line = format!(
        r#"{{"vertices": {}, "iterations": {iterations}, "ours_per_iteration_s": {}, "energy": {energy}"#,
        rest.len(),
        times[2]
    );
    let (lo, hi) = bounding_box(&rest);
    let diag = (hi - lo).norm();
    // `--compare` (libigl's result) and `--reference` (the double-precision reference
    // of xtask/peers/arap.py), each as the energy at that result and the distance.
    for (flag, prefix) in [("--compare", ""), ("--reference", "reference_")] {
        let Some(path) = value(flag) else { continue };
        let other: Vec<Vector3<f64>> = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("{path}: {e}"))
            .lines()
            .map(|l| {
                let f: Vec<f64> = l.split_whitespace().map(|x| x.parse().expect("number")).collect();
                Vector3::new(f[0], f[1], f[2])
            })
            .collect();
        let max_d = ours.positions.iter().zip(&other).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
        let e_other = problem.energy_at(&other);
        line += &format!(
            r#", "{prefix}other_energy": {e_other}, "{prefix}energy_relative_difference": {}, "{prefix}max_distance_over_diagonal": {}"#,
            (energy - e_other).abs() / e_other,
            max_d / diag
        );
    }
    println!("{line}}}");
}
