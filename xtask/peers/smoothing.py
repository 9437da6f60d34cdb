"""Denoising captured sequences: 3D+t implicit smoothing beside per-frame and temporal
filtering, on real data with known clean positions.

    python smoothing.py OUT.json SEQ_DIR:FRAMES [SEQ_DIR:FRAMES ...]

For each sequence (its first FRAMES frames): Gaussian noise of 0.003 times the bounding
-box diagonal (spacetime.noise, seed 1) is added; each method runs over a sweep of its
parameters and reports the best RMS vertex error to the clean frames (divided by the
diagonal), its parameters, and the median time of 3 runs of one step at them:

- per-frame: libigl's cotmatrix and massmatrix (Voronoi), one implicit step
  (M - h L) x' = M x per frame, solved by scipy (SuperLU), h = s * mean_edge^2;
- temporal: scipy.ndimage.gaussian_filter1d of every vertex path (mode reflect);
- temporal then per-frame: the two in sequence, both swept;
- 3D+t: spacetime.smooth, one step, alpha_relative and strength swept.
"""

import json
import os
import statistics
import sys
import time

import numpy as np
import scipy.ndimage
import scipy.sparse
import scipy.sparse.linalg

import igl
import spacetime

STRENGTHS = [0.05, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 5.0]
SIGMAS = [0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0]
ALPHAS = [0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 100.0]


def rms(frames, clean, diag):
    return float(np.sqrt(np.mean(np.sum((frames - clean) ** 2, axis=2))) / diag)


def mean_edge(frames, faces):
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    e = np.unique(np.sort(e, axis=1), axis=0)
    return float(np.mean(np.linalg.norm(frames[:, e[:, 0]] - frames[:, e[:, 1]], axis=2)))


def per_frame(frames, faces, h):
    out = np.empty_like(frames)
    for k in range(frames.shape[0]):
        v = frames[k]
        l = igl.cotmatrix(v, faces)
        m = igl.massmatrix(v, faces, igl.MASSMATRIX_TYPE_VORONOI)
        a = (m - h * l).tocsc()
        out[k] = scipy.sparse.linalg.spsolve(a, m @ v)
    return out


def temporal(frames, sigma):
    return scipy.ndimage.gaussian_filter1d(frames, sigma, axis=0)


def ours(seq, alpha_relative, strength):
    frames, _ = spacetime.smooth(seq, alpha_relative=alpha_relative, strength=strength)
    return frames


def median_time(f, runs=3):
    ts = []
    for _ in range(runs):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def best(results):
    return min(results, key=lambda r: r[0])


def run_case(path, count):
    full = spacetime.read_sequence(path)
    clean = spacetime.Sequence(np.asarray(full.frames)[:count], full.faces, np.asarray(full.times)[:count])
    noisy = spacetime.noise(clean, 0.003, seed=1)
    c, x, faces = np.asarray(clean.frames), np.asarray(noisy.frames), np.asarray(noisy.faces)
    lo, hi = c.reshape(-1, 3).min(0), c.reshape(-1, 3).max(0)
    diag = float(np.linalg.norm(hi - lo))
    l2 = mean_edge(x, faces) ** 2
    rows = {"noisy": {"error": rms(x, c, diag), "params": {}, "seconds": 0.0}}
    pf = best([(rms(per_frame(x, faces, s * l2), c, diag), s) for s in STRENGTHS])
    rows["per-frame (libigl)"] = {
        "error": pf[0],
        "params": {"strength": pf[1]},
        "seconds": median_time(lambda: per_frame(x, faces, pf[1] * l2)),
    }
    tp = best([(rms(temporal(x, s), c, diag), s) for s in SIGMAS])
    rows["temporal (gaussian_filter1d)"] = {
        "error": tp[0],
        "params": {"sigma": tp[1]},
        "seconds": median_time(lambda: temporal(x, tp[1])),
    }
    both = best([(rms(per_frame(temporal(x, g), faces, s * l2), c, diag), (g, s)) for g in SIGMAS for s in STRENGTHS])
    rows["temporal, then per-frame"] = {
        "error": both[0],
        "params": {"sigma": both[1][0], "strength": both[1][1]},
        "seconds": median_time(lambda: per_frame(temporal(x, both[1][0]), faces, both[1][1] * l2)),
    }
    st = best([(rms(ours(noisy, a, s), c, diag), (a, s)) for a in ALPHAS for s in STRENGTHS])
    rows["3D+t (spacetime.smooth)"] = {
        "error": st[0],
        "params": {"alpha_relative": st[1][0], "strength": st[1][1]},
        "seconds": median_time(lambda: ours(noisy, *st[1])),
    }
    others = [v["error"] for k, v in rows.items() if k not in ("noisy", "3D+t (spacetime.smooth)")]
    return {
        "case": os.path.basename(os.path.normpath(path)),
        "frames": count,
        "vertices": clean.n_vertices,
        "methods": rows,
        "ours_below_best_other": 1.0 - st[0] / min(others),
        "ours_time_over_per_frame": rows["3D+t (spacetime.smooth)"]["seconds"] / rows["per-frame (libigl)"]["seconds"],
    }


def main():
    out = sys.argv[1]
    cases = []
    for arg in sys.argv[2:]:
        path, count = arg.rsplit(":", 1)
        cases.append(run_case(path, int(count)))
        c = cases[-1]
        print(f"\n{c['case']}, first {c['frames']} frames ({c['vertices']} vertices), noise 0.003 x diagonal, seed 1")
        print("| method | best RMS error / diagonal | at | one step |")
        print("|---|---|---|---|")
        for name, r in c["methods"].items():
            params = ", ".join(f"{k} {v:g}" for k, v in r["params"].items()) or "-"
            print(f"| {name} | {r['error']:.3e} | {params} | {r['seconds']:.3f} s |")
        print(
            f"ours {100 * c['ours_below_best_other']:.1f}% below the best other method; "
            f"one step {c['ours_time_over_per_frame']:.2f}x the per-frame libigl time"
        )
    with open(out, "w") as f:
        json.dump(cases, f, indent=1)


if __name__ == "__main__":
    main()
