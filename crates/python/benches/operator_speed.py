"""spacetime.operator beside the Rust build it wraps, in one run: time and peak memory.

    python crates/python/benches/operator_speed.py SEQ_DIR [ASSEMBLY_TIMING_BINARY]

Time: five alternating rounds of (the median of 7 ``SpacetimeOperator::new`` of
``cargo run --release -p spacetime-dec --example assembly_timing -- SEQ_DIR`` on 2
threads; the median of 7 builds of ``spacetime.operator(seq, alpha=1.0)``, 2 threads,
the default pool here); the medians of the rounds and their ratio. Pass the example
binary built in the same profile as the wheel. Memory: the peak
resident size after reading, after building the operator, and after taking
``.stiffness`` as scipy CSR (one copy of the values and int32 indices beyond the
operator's own matrix is the promise). Prints one JSON object.
"""

import json
import resource
import statistics
import subprocess
import sys
import time

import spacetime


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def rust_build_s(binary: str, seq_dir: str) -> float:
    out = subprocess.run([binary, seq_dir], capture_output=True, text=True, check=True).stdout
    rows = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    return next(r["build_s"] for r in rows if r["threads"] == 2 and not r["case"].startswith("ellipsoid"))


def python_build_s(seq) -> float:
    times = []
    for _ in range(7):
        t = time.perf_counter()
        spacetime.operator(seq, alpha=1.0)
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> None:
    seq_dir = sys.argv[1]
    binary = sys.argv[2] if len(sys.argv) > 2 else None
    seq = spacetime.read_sequence(seq_dir)
    after_read = peak_mb()
    op = spacetime.operator(seq, alpha=1.0)
    after_operator = peak_mb()
    w = op.stiffness
    after_csr = peak_mb()
    rust, python = [], []
    for _ in range(5):
        if binary:
            rust.append(rust_build_s(binary, seq_dir))
        python.append(python_build_s(seq))
    nnz = int(w.nnz)
    r, p = (statistics.median(rust) if rust else None), statistics.median(python)
    result = {
        "sequence": seq_dir,
        "frames": seq.n_frames,
        "vertices": seq.n_vertices,
        "nnz": nnz,
        "python_build_s": p,
        "rust_build_s": r,
        "ratio": None if r is None else p / r,
        "python_rounds_s": python,
        "rust_rounds_s": rust,
        "peak_mb_after_read": after_read,
        "peak_mb_after_operator": after_operator,
        "peak_mb_after_stiffness_csr": after_csr,
        "csr_copy_mb": (nnz * (8 + w.indices.itemsize) + w.indptr.nbytes) / 2**20,
        "rust_matrix_mb": (nnz * 16 + w.indptr.size * 8) / 2**20,
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
