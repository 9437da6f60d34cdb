"""The lowest eigenpairs of the 3D+t pencil: spacetime.eigs beside scipy's eigsh.

    python spectrum.py OUT.json SEQ_DIR FIRST LAST K [K ...]

On frames FIRST..LAST of the sequence (alpha_relative 1), for each K: our eigs and
scipy.sparse.linalg.eigsh(W, K, M, sigma=-1e-8) with its default SuperLU and, where
scikit-sparse is installed, with CHOLMOD as the shift-invert operator (same tolerance,
1e-12). Each run in its own process, which reports its time and peak memory; the
eigenvalues are compared with ours (relative to the largest).
"""

import json
import os
import resource
import subprocess
import sys
import time


def worker(method, seq_dir, first, last, k):
    import numpy as np
    import scipy.sparse.linalg as sla

    import spacetime

    full = spacetime.read_sequence(seq_dir)
    f = np.asarray(full.frames)[first : last + 1]
    seq = spacetime.Sequence(f, full.faces)
    op = spacetime.operator(seq, alpha_relative=1.0)
    w, m = op.stiffness.tocsc(), op.mass.tocsc()
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t = time.perf_counter()
    if method == "ours":
        values, _ = spacetime.eigs(op, k)
    elif method == "eigsh-superlu":
        values = sla.eigsh(w, k=k, M=m, sigma=-1e-8, tol=1e-12, return_eigenvectors=True)[0]
    else:
        from sksparse.cholmod import cholesky

        factor = cholesky((w + 1e-8 * m).tocsc())
        opinv = sla.LinearOperator(w.shape, matvec=factor, dtype=float)
        values = sla.eigsh(w, k=k, M=m, sigma=-1e-8, OPinv=opinv, tol=1e-12)[0]
    seconds = time.perf_counter() - t
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(json.dumps({"values": sorted(map(float, values)), "seconds": seconds, "peak_mb": peak / 1024,
                      "above_setup_mb": (peak - base) / 1024, "n": int(w.shape[0])}))


def main():
    if sys.argv[1] == "--worker":
        worker(sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5]), int(sys.argv[6]))
        return
    out, seq_dir, first, last = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4]
    methods = ["ours", "eigsh-superlu"]
    try:
        import sksparse.cholmod  # noqa: F401

        methods.append("eigsh-cholmod")
    except ImportError:
        print("(scikit-sparse absent: eigsh with CHOLMOD not run)")
    # What CHOLMOD's libblas.so.3 resolves to: the first on LD_LIBRARY_PATH (MKL, set by
    # the harness), else the system's alternative.
    candidates = [os.path.join(d, "libblas.so.3") for d in os.environ.get("LD_LIBRARY_PATH", "").split(":") if d]
    blas = next((os.path.realpath(c) for c in candidates if os.path.exists(c)),
                os.path.realpath("/usr/lib/x86_64-linux-gnu/libblas.so.3"))
    print(f"(CHOLMOD's BLAS: {blas})")
    rows = []
    for k in map(int, sys.argv[5:]):
        results = {}
        for method in methods:
            # Two threads each: rayon's (ours) and the BLAS's (CHOLMOD's supernodes).
            env = dict(os.environ, RAYON_NUM_THREADS="2", OPENBLAS_NUM_THREADS="2", OMP_NUM_THREADS="2",
                       MKL_NUM_THREADS="2")
            p = subprocess.run([sys.executable, __file__, "--worker", method, seq_dir, first, last, str(k)],
                               capture_output=True, text=True, env=env)
            if p.returncode != 0:
                results[method] = {"error": p.stderr.strip().splitlines()[-1:]}
                continue
            results[method] = json.loads(p.stdout.strip().splitlines()[-1])
        ours = results["ours"]["values"]
        for method, r in results.items():
            if "values" in r:
                r["max_rel_diff_to_ours"] = max(abs(a - b) for a, b in zip(r["values"], ours)) / max(abs(ours[-1]), 1e-300)
        rows.append({"k": k, "n": results["ours"].get("n"), "blas": blas, "results": results})
        print(f"\nk = {k}, n = {results['ours'].get('n')}")
        print("| method | time | peak memory | above set-up | eigenvalues vs ours |")
        print("|---|---|---|---|---|")
        for method, r in results.items():
            if "values" in r:
                print(f"| {method} | {r['seconds']:.2f} s | {r['peak_mb']:.0f} MB | {r['above_setup_mb']:.0f} MB | "
                      f"{r['max_rel_diff_to_ours']:.1e} |")
            else:
                print(f"| {method} | failed: {r['error']} | | | |")
    with open(out, "w") as f:
        json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
