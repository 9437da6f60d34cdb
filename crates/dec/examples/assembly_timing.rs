//! Times the 3D+t assembly (measures and stiffness) on 1 and 2 threads, release build:
//! `cargo run --release -p spacetime-dec --example assembly_timing -- [SEQ_DIR...] [--write-ellipsoid DIR] [--serve]`.
//!
//! Cases: each SEQ_DIR given, and `fixtures::breathing_ellipsoid(19)` (10,242 vertices),
//! about the size of the paper's largest sequence. Prints one JSON object per case and thread count: the median of 7 runs of a
//! full build (`SpacetimeOperator::new`: pattern, measures, values) and of a numeric
//! refill (`update`, new alpha).
//!
//! With `--serve` it prints one JSON object per case (`case`, `frames`, `vertices`) and
//! `ready`, then times one full build for each line `CASE THREADS` read from standard
//! input and prints its seconds: `cargo xtask peers` alternates such runs with libigl's
//! in one session, so that each pair of timings sees the same phase of the machine.

use spacetime_dec::SpacetimeOperator;
use spacetime_geometry::{fixtures, Metric, Sequence};
use spacetime_io::{read_sequence, write_frames, FrameFormat, ReadOptions, SequenceSource};
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut cases: Vec<(String, Sequence)> = Vec::new();
    let mut i = 0;
    let mut write_dir = None;
    let mut serve_mode = false;
    while i < args.len() {
        if args[i] == "--serve" {
            serve_mode = true;
            i += 1;
            continue;
        }
        if args[i] == "--write-ellipsoid" {
            write_dir = args.get(i + 1).cloned();
            i += 2;
            continue;
        }
        let s = read_sequence(&SequenceSource::Directory(args[i].clone().into()), &ReadOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        let name = std::path::Path::new(&args[i]).file_name().unwrap().to_string_lossy().into_owned();
        cases.push((name, s.sequence));
        i += 1;
    }
    let e = fixtures::breathing_ellipsoid(19);
    if let Some(d) = write_dir {
        let names: Vec<String> = (0..e.n_frames()).map(|k| format!("{k:04}.obj")).collect();
        write_frames(std::path::Path::new(&d), &names, &e, FrameFormat::Obj, &Default::default())
            .expect("write ellipsoid");
    }
    cases.push(("ellipsoid-10242x19".into(), e));
    if serve_mode {
        serve(&cases);
        return;
    }
    for (name, seq) in &cases {
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let (build, refill) = pool.install(|| {
                let m = Metric::new(1.0).unwrap();
                let mut build = Vec::new();
                let mut op = SpacetimeOperator::new(seq, m).unwrap();
                for _ in 0..7 {
                    let t = Instant::now();
                    op = SpacetimeOperator::new(seq, m).unwrap();
                    build.push(t.elapsed().as_secs_f64());
                }
                let mut refill = Vec::new();
                for r in 0..7 {
                    let t = Instant::now();
                    op.update(seq, Metric::new(1.0 + r as f64).unwrap()).unwrap();
                    refill.push(t.elapsed().as_secs_f64());
                }
                (median(build), median(refill))
            });
            println!(
                "{{\"case\": \"{name}\", \"frames\": {}, \"vertices\": {}, \"threads\": {threads}, \"build_s\": {build:.6}, \"refill_s\": {refill:.6}}}",
                seq.n_frames(),
                seq.n_vertices()
            );
        }
    }
}

/// The `--serve` loop (module docs).
fn serve(cases: &[(String, Sequence)]) {
    use std::io::{BufRead, Write};
    let pools: Vec<rayon::ThreadPool> =
        [1, 2].iter().map(|&n| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap()).collect();
    let mut out = std::io::stdout().lock();
    for (name, seq) in cases {
        let (k, v) = (seq.n_frames(), seq.n_vertices());
        writeln!(out, "{{\"case\": \"{name}\", \"frames\": {k}, \"vertices\": {v}}}").unwrap();
    }
    writeln!(out, "ready").unwrap();
    out.flush().unwrap();
    let m = Metric::new(1.0).unwrap();
    let mut last = None;
    for line in std::io::stdin().lock().lines() {
        let line = line.unwrap();
        let mut words = line.split_whitespace();
        let (Some(case), Some(threads)) = (words.next(), words.next()) else { continue };
        let seq = &cases.iter().find(|(name, _)| name == case).unwrap_or_else(|| panic!("no case {case}")).1;
        let pool = &pools[usize::from(threads == "2")];
        // As in the runs above: the previous operator is dropped within the timing, once
        // the new one is built (libigl's matrices are freed within its K calls too).
        let seconds = pool.install(|| {
            let t = Instant::now();
            last = Some(SpacetimeOperator::new(seq, m).unwrap());
            t.elapsed().as_secs_f64()
        });
        writeln!(out, "{seconds:.6}").unwrap();
        out.flush().unwrap();
    }
}
