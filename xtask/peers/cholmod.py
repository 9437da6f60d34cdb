"""CHOLMOD (scikit-sparse) on a block-tridiagonal stiffness, soft-constrained as
crates/blocktri/examples/solver_timing.rs does it (first and last blocks + 100 x the
mean diagonal), with METIS and AMD orderings.

usage: cholmod.py W.mtx K [REPEAT]

Prints one JSON line per ordering: analyse, factorise and 4-column solve times (median
of REPEAT), nnz(L) and the relative residual reached.
"""
import json, sys, time
import numpy as np
import scipy.io, scipy.sparse as sp
from sksparse import cholmod

path, k = sys.argv[1], int(sys.argv[2])
repeat = int(sys.argv[3]) if len(sys.argv) > 3 else 3
W = sp.csc_matrix(scipy.io.mmread(path))
n = W.shape[0] // k
mean = W.diagonal().mean()
d = np.zeros(W.shape[0])
d[:n] = 100 * mean
d[(k - 1) * n:] = 100 * mean
A = sp.csc_matrix(W + sp.diags(d))
i = np.arange(A.shape[0])[:, None]
c = np.arange(4)[None, :]
B = ((i * 31 + c * 17) % 23) / 23.0 - 0.5
for ordering in ["metis", "amd"]:
    an, fa, so = [], [], []
    for _ in range(repeat):
        t = time.perf_counter()
        f = cholmod.analyze(A, mode="supernodal", ordering_method=ordering)
        an.append(time.perf_counter() - t)
        t = time.perf_counter()
        f.cholesky_inplace(A)
        fa.append(time.perf_counter() - t)
        t = time.perf_counter()
        X = f(B)
        so.append(time.perf_counter() - t)
    L = f.L()
    res = max(np.linalg.norm(A @ X[:, j] - B[:, j]) / np.linalg.norm(B[:, j]) for j in range(4))
    print(json.dumps({"solver": f"cholmod-{ordering}", "analyse_s": float(np.median(an)), "factorise_s": float(np.median(fa)),
                      "solve4_s": float(np.median(so)), "nnz_l": int(L.nnz), "residual": float(res)}), flush=True)
