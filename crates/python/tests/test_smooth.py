"""Smoothing and noise from Python: the same bits as the CLI, and the still-sequence
identity against a static implicit step computed here with scipy."""

import json

import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.linalg

import spacetime
from test_operator import barycentric_stiffness


def test_smooth_and_noise_equal_the_cli(tmp_path, cli, fixture_dir):
    d = fixture_dir("wobbling-sphere", 5)
    cli("noise", d, "--sigma", "0.004", "--seed", "3", "--out", tmp_path / "noisy")
    noisy = spacetime.read_sequence(tmp_path / "noisy")
    mine = spacetime.noise(spacetime.read_sequence(d), 0.004, seed=3)
    assert np.array_equal(np.asarray(mine.frames), np.asarray(noisy.frames))
    cli("smooth", tmp_path / "noisy", "--alpha-relative", "2", "--strength", "0.4", "--steps", "2",
        "--fixed-frames", "0", "--out", tmp_path / "smoothed", "--report", tmp_path / "r.json")
    expected = spacetime.read_sequence(tmp_path / "smoothed").frames
    frames, report = spacetime.smooth(noisy, alpha_relative=2.0, strength=0.4, steps=2, fixed_frames=[0])
    assert np.array_equal(frames, np.asarray(expected))
    cli_report = json.loads((tmp_path / "r.json").read_text())
    for key in ("alpha", "h", "steps", "solver", "linear_iterations", "fixed_frames"):
        assert report[key] == cli_report[key], key
    assert np.array_equal(frames[0], np.asarray(noisy.frames[0]))


def test_a_still_sequence_takes_the_static_step(fixture_dir):
    base = spacetime.read_sequence(fixture_dir("wobbling-sphere", 2))
    x = np.array(base.frames[1])
    seq = spacetime.Sequence(np.repeat(x[None], 4, axis=0), base.faces, [0.0, 0.3, 1.0, 2.5])
    frames, report = spacetime.smooth(seq, alpha=0.25, strength=0.7, solver="direct")
    ws, area = barycentric_stiffness(x, np.asarray(base.faces))
    a = (scipy.sparse.diags(area) + report["h"] * ws).tocsc()
    expected = np.column_stack([scipy.sparse.linalg.spsolve(a, area * x[:, c]) for c in range(3)])
    for k in range(4):
        assert np.abs(frames[k] - expected).max() <= 1e-12


def test_smoothing_errors_name_the_option(fixture_dir):
    seq = spacetime.read_sequence(fixture_dir("bar", 3))
    for kw, needle in [
        (dict(alpha_relative=1.0, strength=-1.0), "strength: must be positive and finite, got -1"),
        (dict(strength=1.0), "give exactly one of alpha and alpha_relative"),
        (dict(alpha=1.0, strength=1.0, fixed_frames=[7]), "fixed_frames: frame 7 does not exist"),
        (dict(alpha=1.0, strength=1.0, solver="cg"), 'solver must be "auto", "pcg" or "direct"'),
    ]:
        with pytest.raises(spacetime.SpacetimeError) as e:
            spacetime.smooth(seq, **kw)
        assert needle in str(e.value), str(e.value)


def exact_step(seq, alpha, h):
    """The step ``(M + h W) X' = M X`` solved in exact rational arithmetic (Python's
    ``Fraction``), ``W`` and ``M`` the operator's as doubles (exact as fractions) and
    ``W``'s diagonal the negated sum of its row (the spec's zero row sums, exact here,
    where a stored diagonal carries the rounding of the sum): the step without any
    rounding in the solve, rounded once to doubles."""
    from fractions import Fraction

    op = spacetime.operator(seq, alpha=alpha)
    w, mass = op.stiffness.tocsr(), op.mass.diagonal()
    x = np.asarray(seq.frames).reshape(-1, 3)
    n = len(mass)
    a = [dict() for _ in range(n)]
    for r in range(n):
        a[r][r] = Fraction(float(mass[r]))
        for j in range(w.indptr[r], w.indptr[r + 1]):
            c = int(w.indices[j])
            if c != r:
                e = Fraction(float(w.data[j])) * Fraction(h)
                a[r][c] = a[r].get(c, Fraction(0)) + e
                a[r][r] -= e
    b = [[Fraction(float(mass[r])) * Fraction(float(x[r][k])) for k in range(3)] for r in range(n)]
    for i in range(n):  # symmetric positive definite: no pivoting
        for r in [r for r in range(i + 1, n) if i in a[r]]:
            f = a[r].pop(i) / a[i][i]
            for c, e in a[i].items():
                if c > i:
                    a[r][c] = a[r].get(c, Fraction(0)) - f * e
            b[r] = [b[r][k] - f * b[i][k] for k in range(3)]
    out = [None] * n
    for i in reversed(range(n)):
        out[i] = [(b[i][k] - sum(e * out[c][k] for c, e in a[i].items() if c > i)) / a[i][i] for k in range(3)]
    return np.array([[float(v) for v in row] for row in out])


def octahedra(which):
    """Four frames of an octahedron: ``still-vertices`` moves three vertices in every
    frame and holds three still; ``still-slabs`` holds all still but vertex 0 across its
    middle slab and vertex 2 across its first."""
    base = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    faces = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    frames = np.array([base.copy() for _ in range(4)])
    if which == "still-vertices":
        frames += np.array([[0.1 * np.sin(k + i) if i < 3 else 0.0, 0.05 * k * (i == 0), 0.0]
                            for k in range(4) for i in range(6)]).reshape(4, 6, 3)
    else:
        frames[2:, 0, 0] += 0.3
        frames[1:, 2, 1] += 0.2
    return spacetime.Sequence(frames, faces)


@pytest.mark.parametrize("which", ["still-vertices", "still-slabs"])
@pytest.mark.parametrize("relative", [1.0, 1e-6, 1e-13, 1e-16, 1e-24, 1e-40])
def test_short_time_steps_keep_the_steps_digits_against_exact_arithmetic(which, relative):
    """Far below the natural alpha the time steps' stiffness outweighs the rest of the
    rows of still runs of the paths (2e13 times at 1e-16 on ``still-vertices``). One
    solve lost their means to its rounding (3e-7 of the move at 1e-16, refused from
    1e-24 on; ``still-slabs``: 1.9e-11 at 1e-10, refused from 1e-14 on; until
    2026-12-25); as stiff segments and deviations the step is the exact one to 1e-12."""
    seq = octahedra(which)
    frames, report = spacetime.smooth(seq, alpha_relative=relative, strength=1.0)
    exact = exact_step(seq, report["alpha"], report["h"])
    move = np.abs(exact - np.asarray(seq.frames).reshape(-1, 3)).max()
    assert move > 0.2
    assert np.abs(frames.reshape(-1, 3) - exact).max() <= 1e-12 * move
    assert report["split_steps"] == (0 if relative == 1.0 else 1)
