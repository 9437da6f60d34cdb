"""MKL's dpotrf and dgemm on one thread, at the shapes of
crates/blocktri/examples/dense_kernels.rs (the dense kernels under faer's supernodal
Cholesky), through ctypes on the peers venv's libmkl_rt.

usage: dense_mkl.py LIBMKL_RT

Prints one JSON line per kernel and shape, as the example does: the median seconds of
5 runs and the rate in GFlop/s.
"""
import ctypes, json, math, sys, time
import numpy as np

mkl = ctypes.CDLL(sys.argv[1])
mkl.MKL_Set_Num_Threads(1)
c_int, c_double, c_char = ctypes.c_int, ctypes.c_double, ctypes.c_char
ref = ctypes.byref
ptr = lambda a: a.ctypes.data_as(ctypes.c_void_p)
rng = np.random.default_rng(1)


def median(time_once):
    return float(np.median([time_once() for _ in range(5)]))


for n in [1000, 3000]:
    b = rng.random((n, n))
    a = np.asfortranarray(b @ b.T + n * np.eye(n))

    def potrf():
        l = a.copy(order="F")
        info = c_int(0)
        t = time.perf_counter()
        mkl.dpotrf_(ref(c_char(b"L")), ref(c_int(n)), ptr(l), ref(c_int(n)), ref(info))
        elapsed = time.perf_counter() - t
        assert info.value == 0
        return elapsed

    s = median(potrf)
    print(json.dumps({"kernel": "cholesky", "shape": f"{n}", "seconds": s, "gflops": n**3 / 3 / s / 1e9}), flush=True)

for m, n, k in [(2000, 2000, 2000), (3000, 256, 256), (1000, 128, 512), (500, 64, 64)]:
    a = np.asfortranarray(rng.random((m, k)))
    b = np.asfortranarray(rng.random((n, k)))
    c = np.asfortranarray(np.zeros((m, n)))
    reps = math.ceil(2e9 / (2 * m * n * k))
    # C -= A B^T, column-major.
    args = [ref(c_char(b"N")), ref(c_char(b"T")), ref(c_int(m)), ref(c_int(n)), ref(c_int(k)), ref(c_double(-1.0)),
            ptr(a), ref(c_int(m)), ptr(b), ref(c_int(n)), ref(c_double(1.0)), ptr(c), ref(c_int(m))]

    def gemm():
        t = time.perf_counter()
        for _ in range(reps):
            mkl.dgemm_(*args)
        return (time.perf_counter() - t) / reps

    s = median(gemm)
    print(json.dumps({"kernel": "gemm", "shape": f"{m}x{n}x{k}", "seconds": s, "gflops": 2 * m * n * k / s / 1e9}),
          flush=True)
