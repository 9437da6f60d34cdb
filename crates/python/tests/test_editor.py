"""The prepared editor: a drag of warm-started re-solves ends where a fresh edit at the
final targets ends (to the stop tolerance), the handles sit exactly at their targets,
the warm starts save iterations, and bad targets are errors."""

import numpy as np
import pytest

import spacetime

EDIT = {
    "keyframe": 4,
    "alpha": 1.0,
    # Tight: differently started solves stop about 170 tolerances apart in the key frame
    # (its static ARAP converges slowly) and their relative energies about 340 apart
    # (measured at 1e-8, 1e-10 and 1e-12: both scale with the tolerance), so the 1e-6
    # energy check below needs 1e-10.
    "tolerance": 1e-10,
    "roi": {"box": {"min": [-1, 0.5, -1], "max": [2, 11, 2]}},
    "handles": [{"select": {"box": {"min": [-1, 9.5, -1], "max": [2, 11, 2]}}, "translate": [0.6, 0, 0]}],
}


def test_a_drag_ends_where_a_fresh_edit_ends(fixture_dir):
    seq = spacetime.read_sequence(fixture_dir("bar", 5))
    editor = spacetime.Editor(seq, EDIT)
    handles = editor.handles
    assert len(handles) > 0 and np.all(np.diff(handles) > 0)
    key = np.asarray(seq.frames)[4][handles]
    iterations = []
    for step in range(1, 5):
        target = key + np.array([0.6 * step / 4, 0.0, 0.0])
        frames, report = editor.solve(target)
        assert np.array_equal(frames[4][handles], target), "the handles must sit at their targets"
        assert report["converged"]
        iterations.append(report["iterations"])
    fresh, fresh_report = spacetime.edit(seq, EDIT)
    # Both converged to the same tolerance: the same minimum, to the stop rule's size.
    tol = fresh_report["tolerance"]
    assert np.abs(frames - fresh).max() <= 20 * tol
    e_drag, e_fresh = report["energy"][-1], fresh_report["energy"][-1]
    assert abs(e_drag - e_fresh) <= 1e-6 * abs(e_fresh)
    # A quarter of the move from the last solution takes fewer iterations than the
    # whole move from the initial guess, over the three warm steps together (each on
    # its own is within an iteration or two of the fresh edit's count: 33 against 34).
    assert sum(iterations[1:]) < 3 * fresh_report["iterations"]


def test_bad_targets_are_errors(fixture_dir):
    seq = spacetime.read_sequence(fixture_dir("bar", 5))
    editor = spacetime.Editor(seq, EDIT)
    h = len(editor.handles)
    with pytest.raises(spacetime.SpacetimeError, match=rf"shape \({h}, 3\)"):
        editor.solve(np.zeros((h + 1, 3)))
    bad = np.zeros((h, 3))
    bad[0, 1] = np.nan
    with pytest.raises(spacetime.SpacetimeError, match="target 0 is not finite"):
        editor.solve(bad)
    # Text is no position (numpy would convert "0.5" to 0.5).
    with pytest.raises(spacetime.SpacetimeError, match="targets must hold numbers, got dtype <U3"):
        editor.solve(np.full((h, 3), "0.5"))
    with pytest.raises(spacetime.SpacetimeError):
        spacetime.Editor(seq, {"keyframe": 9, "handles": []})


def test_a_refused_solve_leaves_the_editor_usable(fixture_dir):
    # Targets far beyond the mesh's scale (here 1e200: every energy would overflow) are
    # refused before any work, as an edit file's are, and the next solve is the one
    # the editor would give without them: before, a solve that failed on the way left
    # its non-finite result as the next one's warm start, and every later solve failed.
    seq = spacetime.read_sequence(fixture_dir("bar", 5))
    key = np.asarray(seq.frames)[4]
    refusing, plain = spacetime.Editor(seq, EDIT), spacetime.Editor(seq, EDIT)
    handles = refusing.handles
    first = key[handles] + [0.3, 0.0, 0.0]
    refusing.solve(first)
    plain.solve(first)
    with pytest.raises(spacetime.SpacetimeError, match="too large for the mesh's scale"):
        refusing.solve(key[handles] * 1e200)
    then = key[handles] + [0.4, 0.0, 0.0]
    (a, ra), (b, rb) = refusing.solve(then), plain.solve(then)
    assert ra["converged"] and np.array_equal(a, b) and ra["energy"] == rb["energy"]


def test_an_edit_beyond_the_memory_it_may_take_is_refused_before_it_allocates(fixture_dir, monkeypatch):
    """Below SPACETIME_MEMORY_LIMIT (standing for a small machine) the frame factors of
    both systems together are refused as the editor is prepared, and the iterations'
    buffers as it solves, each with its figure; the refused solve leaves the editor as
    it was, so with room its solve is a fresh editor's."""
    seq = spacetime.read_sequence(fixture_dir("bar", 5))
    key = np.asarray(seq.frames)[4]
    monkeypatch.setenv("SPACETIME_MEMORY_LIMIT", "50k")
    with pytest.raises(spacetime.SpacetimeError) as e:
        spacetime.Editor(seq, EDIT)
    message = str(e.value)
    assert "a 4D edit of 5 frames of 172 vertices: the factors of 3 frames of 160 unknowns" in message, message
    assert "more than the 51.2 kB available (as SPACETIME_MEMORY_LIMIT sets)" in message, message
    monkeypatch.setenv("SPACETIME_MEMORY_LIMIT", "100k")
    editor = spacetime.Editor(seq, EDIT)
    targets = key[editor.handles] + [0.3, 0.0, 0.0]
    with pytest.raises(spacetime.SpacetimeError, match="a 4D edit of 5 frames of 172 vertices: the buffers of its iter"):
        editor.solve(targets)
    monkeypatch.setenv("SPACETIME_MEMORY_LIMIT", "1G")
    (a, ra), (b, rb) = editor.solve(targets), spacetime.Editor(seq, EDIT).solve(targets)
    assert ra["converged"] and np.array_equal(a, b) and ra["energy"] == rb["energy"]


def test_ctrl_c_stops_an_edit_at_the_next_iteration(cli, tmp_path, interrupted_after):
    """A signal Python has a handler for (Ctrl-C's KeyboardInterrupt) stops `edit` and
    `Editor.solve` at the next iteration, its exception raised: the run used to finish
    first (the whole edit, minutes on a large one). The stopped solve leaves nothing
    behind: the next one, cold, gives the bits of the first cold solve."""
    import time

    out = tmp_path / "sphere"
    cli("fixture", "wobbling-sphere", "--subdivisions", "4", "--frames", "12", "--out", out)
    seq = spacetime.read_sequence(out)
    edit = {
        "keyframe": 6,
        "alpha_relative": 1.0,
        "tolerance": 1e-5,
        "acceleration": "none",  # about 120 iterations of 20-40 ms
        "handles": [{"select": {"vertices": [0]}, "translate": [0.2, 0, 0]}],
    }
    editor = spacetime.Editor(seq, edit)
    target = np.asarray(seq.frames)[6][editor.handles] + [0.2, 0.0, 0.0]
    started = time.perf_counter()
    first, report = editor.solve(target)
    whole = time.perf_counter() - started
    assert report["converged"] and report["iterations"] > 50, report["iterations"]

    stopped, took = interrupted_after(0.2, lambda: spacetime.edit(seq, edit))
    assert stopped, "the edit ran to its end"
    assert took < 0.2 + whole / 3, f"stopped after {took:.2f} s; the whole edit takes {whole:.2f} s"

    stopped, took = interrupted_after(0.2, lambda: editor.solve(target + [0.1, 0.0, 0.0]))
    assert stopped, "the solve ran to its end"
    assert took < 0.2 + whole / 3, f"stopped after {took:.2f} s; a whole solve takes {whole:.2f} s"
    again, _ = editor.solve(target)
    assert np.array_equal(again, first)
