"""K calls of libigl's igl.cotmatrix on the frames of a sequence (the peer of the 3D+t
assembly). Prints one JSON object per directory: the median of 7 timings of all K calls.

With --serve, as the assembly_timing example's --serve: one JSON object per directory
(case, frames, vertices) and "ready", then one timing of all K calls for each line
"CASE ..." read from standard input."""
import json, os, re, sys, time

import igl
import numpy as np


def natural(name):
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]


def frames(d):
    names = sorted((n for n in os.listdir(d) if n.lower().endswith(".obj")), key=natural)
    out = []
    for n in names:
        v, f = igl.read_triangle_mesh(os.path.join(d, n))
        out.append((np.ascontiguousarray(v, dtype=np.float64), np.ascontiguousarray(f, dtype=np.int64)))
    return out


def case(d):
    return os.path.basename(d.rstrip("/"))


def serve(dirs):
    cases = {case(d): frames(d) for d in dirs}
    for name, fr in cases.items():
        print(json.dumps({"case": name, "frames": len(fr), "vertices": int(fr[0][0].shape[0])}))
    print("ready", flush=True)
    for line in sys.stdin:
        words = line.split()
        if not words:
            continue
        fr = cases[words[0]]
        t = time.perf_counter()
        for v, f in fr:
            igl.cotmatrix(v, f)
        print(f"{time.perf_counter() - t:.6f}", flush=True)


if "--serve" in sys.argv:
    serve([a for a in sys.argv[1:] if a != "--serve"])
    sys.exit(0)

for d in sys.argv[1:]:
    fr = frames(d)
    runs = []
    for _ in range(7):
        t = time.perf_counter()
        for v, f in fr:
            igl.cotmatrix(v, f)
        runs.append(time.perf_counter() - t)
    runs.sort()
    print(json.dumps({"case": case(d), "frames": len(fr), "vertices": int(fr[0][0].shape[0]),
                      "igl_cotmatrix_K_calls_s": runs[len(runs) // 2]}))
