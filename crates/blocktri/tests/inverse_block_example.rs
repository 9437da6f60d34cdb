//! The `inverse-block` example, run as a user would run it.

use faer::linalg::solvers::DenseSolveCore;
use spacetime_blocktri::model::grid_in_time;
use std::path::PathBuf;
use std::process::Command;

fn example() -> PathBuf {
    // target/<profile>/deps/<this test> -> target/<profile>/examples/inverse-block
    let exe = std::env::current_exe().unwrap();
    exe.parent()
        .unwrap()
        .parent()
        .unwrap()
        .join("examples")
        .join(format!("inverse-block{}", std::env::consts::EXE_SUFFIX))
}

fn write_mtx(a: &spacetime_blocktri::BlockTridiagonal, path: &std::path::Path) {
    let s = a.to_sparse();
    let mut tri = sprs::TriMat::new((a.dim(), a.dim()));
    for j in 0..a.dim() {
        for p in s.col_ptr()[j]..s.col_ptr()[j + 1] {
            tri.add_triplet(s.row_idx()[p], j, s.val()[p]);
        }
    }
    sprs::io::write_matrix_market(path, &tri).unwrap();
}

fn read_dense(path: &std::path::Path) -> (usize, Vec<f64>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('%'));
    let n: usize = lines.next().unwrap().split_whitespace().next().unwrap().parse().unwrap();
    (n, lines.map(|l| l.trim().parse().unwrap()).collect())
}

#[test]
fn writes_the_requested_block_of_the_inverse() {
    let dir = tempfile::tempdir().unwrap();
    let a = grid_in_time(3, 5, 0.7, 0.05).unwrap();
    let input = dir.path().join("A.mtx");
    write_mtx(&a, &input);
    let inv = a.to_dense().partial_piv_lu().inverse();
    for (i, j) in [(0, 0), (1, 3), (4, 2)] {
        let out = dir.path().join(format!("B{i}{j}.mtx"));
        let status = Command::new(example())
            .arg(&input)
            .args(["--blocks", "5", "--block", &format!("{i},{j}"), "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
        let (n, values) = read_dense(&out);
        assert_eq!(n, 9);
        for c in 0..n {
            for r in 0..n {
                let expected = inv[(i * n + r, j * n + c)];
                assert!((values[c * n + r] - expected).abs() <= 1e-12 * expected.abs().max(1e-3), "({r}, {c})");
            }
        }
    }
}

#[test]
fn a_singular_matrix_is_exit_code_1_saying_singular() {
    let dir = tempfile::tempdir().unwrap();
    let a = grid_in_time(3, 4, 1.0, 0.0).unwrap(); // pure Laplacian: constants in the kernel
    let input = dir.path().join("L.mtx");
    write_mtx(&a, &input);
    let out = dir.path().join("B.mtx");
    let run = Command::new(example())
        .arg(&input)
        .args(["--blocks", "4", "--block", "0,1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("singular"), "{stderr}");
    assert!(!out.exists(), "nothing written for a failed run");
}
