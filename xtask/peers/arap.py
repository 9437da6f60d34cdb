"""libigl's static ARAP (spokes energy) on a mesh with three handle regions, and the
same iteration in double precision with numpy and scipy.

usage: arap.py MESH OUTDIR [ITERATIONS]

Writes OUTDIR/handles.txt ("vertex x y z" per line: the targets),
OUTDIR/igl_result.txt (libigl's deformed positions, one "x y z" per line) and
OUTDIR/double_result.txt (the double-precision reference's), and prints one JSON line
with the median time of arap_solve per iteration and the largest distance between the
two results over the bounding-box diagonal.

The reference repeats libigl's arap_solve step for step (handles set before each local
step, the initial guess the input) with the same cotangent weights (igl.cotmatrix), but
fits rotations by LAPACK's double-precision SVD (numpy) where libigl's fit_rotations
uses its single-precision 3x3 SVD, and solves with scipy's sparse LU. The same
repetition is run twice more with libigl's own fit_rotations in the local step, in
double and in single precision: how far each lands from the reference shows what
libigl's single-precision rotations alone do to the result.
"""
import json, sys, time
import numpy as np
import scipy.sparse.linalg as spla
import igl


def igl_rotations(S, single):
    """Rotations of the covariances S (n x 3 x 3) by igl.fit_rotations; it takes the
    stack with row i * n + k holding row i of S_k, and returns [R_0 R_1 ...]."""
    n = len(S)
    out = igl.fit_rotations(np.ascontiguousarray(np.concatenate([S[:, i, :] for i in range(3)])), single)
    return np.stack([out[:, 3 * k:3 * k + 3] for k in range(n)])


def double_arap(V, F, b, bc, iters, fit=None):
    """libigl's iteration in double precision; `fit` (None: LAPACK's SVD) maps the
    covariances to rotations."""
    n = len(V)
    L = -igl.cotmatrix(V, F).tocsr()  # positive semidefinite: diagonal sum_j w_ij, off -w_ij
    coo = L.tocoo()
    off = coo.row != coo.col
    rows, cols, w = coo.row[off], coo.col[off], -coo.data[off]
    free = np.setdiff1d(np.arange(n), b)
    solve = spla.factorized(L[free][:, free].tocsc())
    Lfb = L[free][:, b]
    E = V[rows] - V[cols]
    U = V.copy()
    for _ in range(iters):
        U[b] = bc
        Ep = U[rows] - U[cols]
        S = np.zeros((n, 3, 3))
        np.add.at(S, rows, w[:, None, None] * E[:, :, None] * Ep[:, None, :])
        if fit is None:
            Us, _, Vt = np.linalg.svd(S)  # singular values descending: the last is the smallest
            R = np.einsum("kji,klj->kil", Vt, Us)  # V U^T
            flip = np.linalg.det(R) < 0
            Us[flip, :, 2] *= -1
            R[flip] = np.einsum("kji,klj->kil", Vt[flip], Us[flip])
        else:
            R = fit(S)
        rhs = np.zeros((n, 3))
        np.add.at(rhs, rows, 0.5 * w[:, None] * np.einsum("kab,kb->ka", R[rows] + R[cols], E))
        B = rhs[free] - Lfb @ bc
        U[free] = np.column_stack([solve(B[:, c]) for c in range(3)])
        U[b] = bc
    return U


mesh, out = sys.argv[1], sys.argv[2]
iters = int(sys.argv[3]) if len(sys.argv) > 3 else 10
V, F = igl.read_triangle_mesh(mesh)
V = V.astype(np.float64)
F = F.astype(np.int64)
lo, hi = V.min(0), V.max(0)
diag = float(np.linalg.norm(hi - lo))
axis = int(np.argmax(hi - lo))
# Three regions along the longest axis: one end fixed, the other end translated,
# a middle band rotated 20 degrees about the longest axis.
t = (V[:, axis] - lo[axis]) / (hi[axis] - lo[axis])
fixed = np.where(t < 0.08)[0]
moved = np.where(t > 0.92)[0]
band = np.where(np.abs(t - 0.5) < 0.03)[0]
shift = np.zeros(3); shift[(axis + 1) % 3] = 0.15 * diag
c = V[band].mean(0)
a = np.radians(20.0)
u = np.zeros(3); u[axis] = 1.0
K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
R = np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K
b = np.concatenate([fixed, moved, band]).astype(np.int64)
bc = np.concatenate([V[fixed], V[moved] + shift, (V[band] - c) @ R.T + c])
with open(f"{out}/handles.txt", "w") as f:
    for i, p in zip(b, bc):
        f.write(f"{int(i)} {float(p[0])!r} {float(p[1])!r} {float(p[2])!r}\n")
times = []
for _ in range(5):
    data = igl.ARAPData()
    data.energy = igl.ARAP_ENERGY_TYPE_SPOKES
    data.max_iter = iters
    igl.arap_precomputation(V, F, 3, b, data)
    U = V.copy()
    t0 = time.perf_counter()
    U = igl.arap_solve(bc, data, U)
    times.append((time.perf_counter() - t0) / iters)
np.savetxt(f"{out}/igl_result.txt", U, fmt="%.17g")
D = double_arap(V, F, b, bc, iters)
np.savetxt(f"{out}/double_result.txt", D, fmt="%.17g")
far = lambda A, B: float(np.linalg.norm(A - B, axis=1).max() / diag)
D64 = double_arap(V, F, b, bc, iters, lambda S: igl_rotations(S, False))
D32 = double_arap(V, F, b, bc, iters, lambda S: igl_rotations(S, True))
print(json.dumps({"mesh": mesh, "vertices": len(V), "handles": len(b), "iterations": iters,
                  "igl_arap_solve_per_iteration_s": float(np.median(times)),
                  "igl_to_double_max_distance_over_diagonal": far(U, D),
                  "igl_fit_rotations_double_to_double_max_distance_over_diagonal": far(D64, D),
                  "igl_fit_rotations_single_to_double_max_distance_over_diagonal": far(D32, D)}))
