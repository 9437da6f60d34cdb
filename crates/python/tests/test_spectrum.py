"""spacetime.eigs against scipy's eigsh on the same pencil, and the CLI's files."""

import json

import numpy as np
import pytest
import scipy.sparse.linalg

import spacetime


def test_eigs_agrees_with_eigsh_and_the_cli(tmp_path, cli, fixture_dir):
    d = fixture_dir("twisting-cylinder", 6)
    seq = spacetime.read_sequence(d)
    op = spacetime.operator(seq, alpha_relative=1.0)
    values, vectors = spacetime.eigs(op, 12)
    assert values.shape == (12,) and vectors.shape == (6 * seq.n_vertices, 12)
    theirs = scipy.sparse.linalg.eigsh(op.stiffness.tocsc(), k=12, M=op.mass.tocsc(), sigma=-1e-8, tol=1e-12)[0]
    assert np.allclose(np.sort(theirs), values, rtol=0, atol=1e-9 * values[-1])
    gram = vectors.T @ (op.mass @ vectors)
    assert np.abs(gram - np.eye(12)).max() <= 1e-10
    resid = op.stiffness @ vectors - (op.mass @ vectors) * values
    assert np.abs(resid).max() <= 1e-9 * abs(op.stiffness).sum(axis=0).max()
    out = tmp_path / "spec"
    cli("spectrum", d, "--alpha-relative", "1", "--count", "12", "--hks", "0.5,2", "--out", out)
    report = json.loads((out / "eigenvalues.json").read_text())
    assert np.array_equal(np.array(report["eigenvalues"]), values)
    assert np.array_equal(np.load(out / "eigenvectors.npy"), vectors)
    hks = np.load(out / "hks.npy")
    expected = (vectors**2) @ np.exp(-np.outer(np.maximum(values, 0), [0.5, 2.0]))
    assert np.allclose(hks, expected, rtol=1e-12, atol=0)
    assert report["constant"] == 0


def test_eigs_refuses_a_spectrum_below_the_pencils_rounding(fixture_dir):
    """At 1e-16 times the natural alpha the lowest eigenvalues are the operator's rounding
    (the spatial weights vanish beside the temporal ones in every diagonal entry): eigs
    says so instead of returning them. scipy's eigsh on the same matrices (shift -1e-8)
    returns 0.55 .. 3.31 for the spectrum's 0 .. 1.67: no reference there either."""
    seq = spacetime.read_sequence(fixture_dir("bar", 3))
    with pytest.raises(spacetime.SpacetimeError) as e:
        spacetime.eigs(spacetime.operator(seq, alpha_relative=1e-16), 6)
    assert "of the 6 lowest eigenvalues lie below" in str(e.value), str(e.value)
    values, _ = spacetime.eigs(spacetime.operator(seq, alpha_relative=1e-6), 6)
    assert values[1] > 0.01


def test_eigs_refuses_a_pencil_beyond_the_memory_it_may_take(fixture_dir, monkeypatch):
    """The factor and the Krylov basis are counted before they are allocated: beyond
    SPACETIME_MEMORY_LIMIT (standing for a small machine) eigs raises with both figures,
    instead of the process being killed; with room the same call runs."""
    op = spacetime.operator(spacetime.read_sequence(fixture_dir("twisting-cylinder", 6)), alpha_relative=1.0)
    monkeypatch.setenv("SPACETIME_MEMORY_LIMIT", "100k")
    with pytest.raises(spacetime.SpacetimeError) as e:
        spacetime.eigs(op, 12)
    message = str(e.value)
    assert "6 frames of 272 vertices are too large for the eigensolver: LOBPCG on 1632" in message, message
    assert "more than the 102.4 kB available (as SPACETIME_MEMORY_LIMIT sets)" in message, message
    monkeypatch.setenv("SPACETIME_MEMORY_LIMIT", "1G")
    values, _ = spacetime.eigs(op, 12)
    assert values.shape == (12,)


def test_eigs_by_lobpcg_agrees_and_a_wrong_solver_is_named(fixture_dir):
    """solver="lobpcg" gives the pairs of the factor (to LOBPCG's tolerance, 1e-10
    relative residual); a solver's name it does not know is named."""
    op = spacetime.operator(spacetime.read_sequence(fixture_dir("twisting-cylinder", 6)), alpha_relative=1.0)
    by_factor, _ = spacetime.eigs(op, 8, solver="shift-invert")
    by_lobpcg, vectors = spacetime.eigs(op, 8, solver="lobpcg")
    assert np.allclose(by_lobpcg, by_factor, rtol=0, atol=1e-8 * by_factor[-1])
    assert np.abs(vectors.T @ (op.mass @ vectors) - np.eye(8)).max() <= 1e-10
    with pytest.raises(spacetime.SpacetimeError, match="solver must be 'auto', 'shift-invert' or 'lobpcg', got 'arpack'"):
        spacetime.eigs(op, 8, solver="arpack")
    with pytest.raises(TypeError, match="solver must be 'auto', 'shift-invert' or 'lobpcg', got NoneType"):
        spacetime.eigs(op, 8, solver=None)


def test_ctrl_c_stops_eigs_at_its_next_step(cli, tmp_path, capfd, interrupted_after):
    """A signal Python has a handler for (Ctrl-C's KeyboardInterrupt) stops eigs at the
    next step of LOBPCG or block of solves of Lanczos, its exception raised: eigs used
    to finish first (minutes for LOBPCG on a large sequence). `progress` says where the
    solver stands every half second."""
    import time

    out = tmp_path / "sphere"
    cli("fixture", "wobbling-sphere", "--subdivisions", "4", "--frames", "12", "--out", out)
    op = spacetime.operator(spacetime.read_sequence(out), alpha_relative=1.0)
    for solver, count in [("lobpcg", 8), ("shift-invert", 40)]:
        started = time.perf_counter()
        values, _ = spacetime.eigs(op, count, solver=solver, progress=True)
        whole = time.perf_counter() - started
        assert values.shape == (count,)
        stopped, took = interrupted_after(whole / 2, lambda: spacetime.eigs(op, count, solver=solver))
        assert stopped, f"{solver} ran to its end"
        assert took < whole / 2 + whole / 4, f"{solver} stopped after {took:.2f} s; the whole takes {whole:.2f} s"
    err = capfd.readouterr().err
    assert "spacetime.eigs: lobpcg step " in err and " of 7 pairs converged, " in err, err
