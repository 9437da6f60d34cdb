//! Criterion benches of the 3D+t assembly, release, on 1 and 2 threads: a full build
//! (`SpacetimeOperator::new`: pattern, measures, values) and a numeric refill (`update`
//! with a new alpha, same pattern) of `fixtures::breathing_ellipsoid(19)` (19 x 10,242,
//! the paper's largest size) and of horse-gallop (48 x 8,431, when `../shared/data` is
//! beside the checkout). `cargo xtask peers` times the same builds beside libigl.
#![allow(missing_docs)] // criterion_group! generates undocumented items.

use criterion::{criterion_group, criterion_main, Criterion};
use spacetime_dec::SpacetimeOperator;
use spacetime_geometry::{fixtures, Metric, Sequence};
use spacetime_io::{read_sequence, ReadOptions, SequenceSource};
use std::path::PathBuf;

fn cases() -> Vec<(&'static str, Sequence)> {
    let mut cases = vec![("ellipsoid_19x10242", fixtures::breathing_ellipsoid(19))];
    let horse = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/sequences/horse-gallop");
    match read_sequence(&SequenceSource::Directory(horse.clone()), &ReadOptions::default()) {
        Ok(read) => cases.push(("horse_gallop_48x8431", read.sequence)),
        Err(e) => eprintln!("assembly bench: skipping horse-gallop ({}: {e})", horse.display()),
    }
    cases
}

fn benches(c: &mut Criterion) {
    let metric = Metric::new(1.0).expect("alpha 1");
    for (name, seq) in cases() {
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
            c.bench_function(&format!("build_{name}_{threads}t"), |b| {
                b.iter(|| pool.install(|| SpacetimeOperator::new(&seq, metric).expect("valid sequence")))
            });
            let mut op = SpacetimeOperator::new(&seq, metric).expect("valid sequence");
            let mut alpha = 1.0;
            c.bench_function(&format!("refill_{name}_{threads}t"), |b| {
                b.iter(|| {
                    alpha = if alpha == 1.0 { 2.0 } else { 1.0 };
                    pool.install(|| op.update(&seq, Metric::new(alpha).expect("alpha")).expect("valid sequence"))
                })
            });
        }
    }
}

criterion_group! {
    name = assembly;
    config = Criterion::default().sample_size(10);
    targets = benches
}
criterion_main!(assembly);
