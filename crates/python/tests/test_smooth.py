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
