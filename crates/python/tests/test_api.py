"""Files, editing, errors, memory and threads: each against the CLI or an independent fact."""

import json
import warnings
import threading
import time

import numpy as np
import pytest

import spacetime

EDIT = {
    "keyframe": 2,
    "alpha_relative": 1.0,
    "tolerance": 1e-5,
    "handles": [{"select": {"sphere": {"center": [0.5, 10.0, 0.5], "radius": 0.8}}, "translate": [0.8, 0.0, 0.3]}],
    "roi": {"box": {"min": [-1, 0.5, -1], "max": [2, 11, 2]}},
}


def test_info_is_the_clis(cli, fixture_dir):
    d = fixture_dir("twisting-cylinder", 6)
    expected = json.loads(cli("info", d, "--json", "--fps", "30").stdout)
    seq = spacetime.read_sequence(d, fps=30)
    assert seq.info() == expected
    assert seq.file_names == expected["frame_files"]
    # In memory: the same counts, no path.
    mem = spacetime.Sequence(seq.frames, seq.faces, seq.times).info()
    assert mem["path"] is None and mem["frame_files"] == []
    assert {k: v for k, v in mem.items() if k not in ("path", "format", "frame_files")} == {
        k: v for k, v in expected.items() if k not in ("path", "format", "frame_files")
    }


def test_edit_equals_the_cli_bit_for_bit(tmp_path, cli, fixture_dir):
    d = fixture_dir("bar", 5)
    edit_file = tmp_path / "edit.json"
    edit_file.write_text(json.dumps(EDIT))
    out = tmp_path / "edited"
    cli("edit", d, "--edit", edit_file, "--out", out, "--report", tmp_path / "report.json")
    expected = spacetime.read_sequence(out).frames
    seq = spacetime.read_sequence(d)
    # numpy values where JSON has numbers and lists (they used to be refused as not JSON).
    with_numpy = dict(EDIT, keyframe=np.int64(2), tolerance=np.float64(1e-5))
    with_numpy["handles"] = [dict(EDIT["handles"][0], translate=np.array([0.8, 0.0, 0.3]))]
    for given in (EDIT, edit_file, str(edit_file), with_numpy):
        frames, report = spacetime.edit(seq, given)
        assert frames.shape == (5, seq.n_vertices, 3) and frames.dtype == np.float64
        assert np.array_equal(frames.view(np.uint64), np.asarray(expected).view(np.uint64))
    cli_report = json.loads((tmp_path / "report.json").read_text())
    for key in ("iterations", "converged", "stop_reason", "energy", "alpha", "linear_iterations", "window"):
        assert report[key] == cli_report[key], key
    assert report["converged"] and report["stop_reason"] == "converged"


def test_written_frames_read_back_bit_for_bit(tmp_path, fixture_dir):
    seq = spacetime.read_sequence(fixture_dir("wobbling-sphere", 3))
    for fmt in ("obj", "ply", "off"):
        paths = spacetime.write_sequence(seq, tmp_path / fmt, fmt)
        assert [p.rsplit("/", 1)[1] for p in paths] == [f"{k:04}.{fmt}" for k in range(3)]
        back = spacetime.read_sequence(tmp_path / fmt)
        assert np.array_equal(np.asarray(back.frames).view(np.uint64), np.asarray(seq.frames).view(np.uint64))
        assert np.array_equal(back.faces, seq.faces)
    # Forced over a longer sequence, the write warns of the frames that join it.
    with pytest.warns(UserWarning, match=r"also holds 1 other frame file\(s\) \(0002.obj\), which join these 2"):
        spacetime.write_sequence(spacetime.Sequence(np.asarray(seq.frames)[:2], seq.faces), tmp_path / "obj", force=True)
    assert len(spacetime.read_sequence(tmp_path / "obj").frames) == 3
    # A directory whose numbers jump reads with a warning naming the jump, unless timed.
    (tmp_path / "obj" / "0002.obj").rename(tmp_path / "obj" / "0005.obj")
    (tmp_path / "obj" / "0003.obj").write_bytes((tmp_path / "obj" / "0000.obj").read_bytes())
    with pytest.warns(UserWarning, match=r"jump from 1 to 3 \(0001.obj to 0003.obj\): 1 frame file\(s\)"):
        assert len(spacetime.read_sequence(tmp_path / "obj").frames) == 4
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        spacetime.read_sequence(tmp_path / "obj", times=[0, 1, 3, 5])
    spacetime.export_gltf(seq, tmp_path / "a.glb")
    assert (tmp_path / "a.glb").read_bytes()[:4] == b"glTF"
    spacetime.render(seq, tmp_path / "a.png", compare=seq, columns=3, size=64)
    assert (tmp_path / "a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    moved = spacetime.Sequence(np.asarray(seq.frames) + [0.3, 0.4, 0.0], seq.faces, seq.times)
    spacetime.view(seq, tmp_path / "v.html", compare=moved)
    page = (tmp_path / "v.html").read_text()
    data = json.loads(page.split('type="application/json">', 1)[1].split("</script>", 1)[0])
    assert np.allclose(data["displacement"]["max"], 0.5) and len(data["sequences"]) == 2


def cli_error(cli, *args):
    p = cli(*args, check=False)
    assert p.returncode == 1 and p.stderr.startswith("error: ")
    return p.stderr[len("error: ") :].strip()


def test_errors_carry_the_clis_message(tmp_path, cli, fixture_dir):
    d = fixture_dir("bar", 3)
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 x 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(spacetime.SpacetimeError) as e:
        spacetime.read_sequence(bad)
    assert str(e.value) == cli_error(cli, "info", bad)
    missing = tmp_path / "missing"
    with pytest.raises(spacetime.SpacetimeError) as e:
        spacetime.read_sequence(missing)
    assert str(e.value) == cli_error(cli, "info", missing)
    with pytest.raises(spacetime.SpacetimeError) as e:
        spacetime.read_sequence(d, times=[0, 1])
    assert str(e.value) == cli_error(cli, "info", d, "--times", "0,1")
    seq = spacetime.read_sequence(d)
    with pytest.raises(spacetime.SpacetimeError) as e:
        spacetime.operator(seq, alpha=1e300)
    assert str(e.value) == cli_error(cli, "operator", d, "--alpha", "1e300", "--out", tmp_path / "w.mtx")
    far = dict(EDIT, handles=[{"select": {"vertices": [0]}, "translate": [1e200, 0, 0]}])
    (tmp_path / "far.json").write_text(json.dumps(far))
    with pytest.raises(spacetime.SpacetimeError) as e:
        spacetime.edit(seq, tmp_path / "far.json")
    assert str(e.value) == cli_error(cli, "edit", d, "--edit", tmp_path / "far.json", "--out", tmp_path / "o")
    assert isinstance(e.value, ValueError)
    # A field found wrong once the operator is built names the file in both (the CLI
    # left the file out).
    stiff = dict(EDIT, constraints="soft", **{"lambda": 1e300})
    (tmp_path / "stiff.json").write_text(json.dumps(stiff))
    with pytest.raises(spacetime.SpacetimeError) as e:
        spacetime.edit(seq, tmp_path / "stiff.json")
    assert str(e.value) == cli_error(cli, "edit", d, "--edit", tmp_path / "stiff.json", "--out", tmp_path / "o")
    assert str(e.value).startswith(f"{tmp_path / 'stiff.json'}: edit file: lambda: 1e300 is more than")
    # An output's extension names its format, in Python as on the command line.
    for write, command, name in [
        (spacetime.render, "render", "film.jpg"),
        (spacetime.export_gltf, "export-gltf", "a.gltf"),
        (spacetime.view, "view", "page"),
    ]:
        with pytest.raises(spacetime.SpacetimeError) as e:
            write(seq, tmp_path / name)
        assert str(e.value) == cli_error(cli, command, d, "--out", tmp_path / name)
        assert "name the file so" in str(e.value) and not (tmp_path / name).exists()


@pytest.mark.parametrize(
    "call, needle",
    [
        (lambda: spacetime.Sequence(np.zeros((2, 3)), [[0, 1, 2]]), "frames must have shape (K, V, 3), got (2, 3)"),
        (lambda: spacetime.Sequence(np.zeros((1, 3, 3)), [[0.0, 1.0, 2.0]]), "faces must hold integer vertex ids"),
        (lambda: spacetime.Sequence(np.eye(3)[None], [[0, 1, 7]]), "faces[0] refers to vertex 7"),
        (lambda: spacetime.Sequence(np.eye(3)[None], [[0, 1, 2]], times=[0, 1]), "2 frame times given for 1 frames"),
        (lambda: spacetime.Sequence([[["a", 0, 0]]], [[0, 0, 0]]), "frames must hold numbers"),
        (lambda: spacetime.Sequence(np.full((1, 3, 3), np.nan), [[0, 1, 2]]), "not a finite number"),
        (lambda: spacetime.read_sequence("x", times=[0], fps=2), "give times or fps, not both"),
    ],
)
def test_wrong_arguments_name_the_argument(call, needle):
    with pytest.raises(spacetime.SpacetimeError, match=None) as e:
        call()
    assert needle in str(e.value), str(e.value)


@pytest.mark.parametrize(
    "call, needle",
    [
        (lambda: spacetime.eigs(None, 3), "op must be a spacetime.Operator, got NoneType"),
        (lambda: spacetime.operator("seq/", alpha=1.0), "seq must be a spacetime.Sequence, got str"),
        (lambda: spacetime.edit(np.zeros((2, 3, 3)), {}), "seq must be a spacetime.Sequence, got ndarray"),
        (lambda: spacetime.Editor([], {}), "seq must be a spacetime.Sequence, got list"),
        (lambda: spacetime.smooth(None, alpha=1.0, strength=1.0), "seq must be a spacetime.Sequence, got NoneType"),
        (lambda: spacetime.eigs(_tiny_operator(), 2.5), "k must be an integer, got float"),
        # operator.index() takes a bool as 0 or 1.
        (lambda: _tiny_operator().block(True, 0), "k must be an integer, got bool"),
        (lambda: spacetime.noise(_tiny_sequence(), 0.1, seed=np.True_), "seed must be an integer, got bool"),
        # float() and bool() would take these: "1" as alpha 1, force="no" as force.
        (lambda: spacetime.operator(_tiny_sequence(), alpha="1"), "alpha must be a number, got str"),
        (lambda: spacetime.operator(_tiny_sequence(), alpha=True), "alpha must be a number, got bool"),
        (lambda: _tiny_operator().update(alpha=[2.0]), "alpha must be a number, got list"),
        (lambda: spacetime.smooth(_tiny_sequence(), alpha=1.0, strength="0.5"), "strength must be a number, got str"),
        (lambda: spacetime.noise(_tiny_sequence(), None), "sigma must be a number, got NoneType"),
        (lambda: spacetime.read_sequence("x", fps="24"), "fps must be a number, got str"),
        (lambda: spacetime.read_sequence("x", times=[0, "1"]), "times[1] must be a number, got str"),
        (lambda: spacetime.read_sequence("x", triangulate=1), "triangulate must be True or False, got int"),
        (lambda: spacetime.write_sequence(_tiny_sequence(), "o", force="no"), "force must be True or False, got str"),
        # str() would name the frame "b'0.obj'".
        (lambda: spacetime.write_sequence(_tiny_sequence(), "o", names=[b"0.obj", b"1.obj"]), "names[0] must be a file name (str), got bytes"),
        # Passed on, a bytes path was "'bytes' object is not an instance of 'str'".
        (lambda: spacetime.read_sequence(b"frames"), "path must be a path (str or os.PathLike), got bytes"),
        (lambda: spacetime.write_sequence(_tiny_sequence(), 7), "dir must be a path (str or os.PathLike), got int"),
        (lambda: spacetime.export_gltf(_tiny_sequence(), None), "path must be a path (str or os.PathLike), got NoneType"),
        (
            lambda: spacetime.smooth(_tiny_sequence(), alpha=1.0, strength=1.0, preserve_volume="False"),
            "preserve_volume must be True or False, got str",
        ),
    ],
)
def test_a_wrong_type_is_a_type_error_naming_the_argument(call, needle):
    with pytest.raises(TypeError) as e:
        call()
    assert needle in str(e.value), str(e.value)


def _tiny_sequence():
    f = np.array([[[0.0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0.0, 0, 1], [1, 0, 1], [0, 1, 1]]])
    return spacetime.Sequence(f, [[0, 1, 2]])


def _tiny_operator():
    return spacetime.operator(_tiny_sequence(), alpha=1.0)


@pytest.mark.parametrize(
    "call, needle",
    [
        (lambda: _tiny_operator().block(-1, 0), "k must be a whole number from 0 to 2^64 - 1, got -1"),
        (lambda: _tiny_operator().block(0, 2**70), "l must be a whole number from 0 to 2^64 - 1, got 1180591620717411303424"),
        (lambda: spacetime.eigs(_tiny_operator(), -3), "k must be a whole number from 0 to 2^64 - 1, got -3"),
    ],
)
def test_an_integer_out_of_range_names_the_argument(call, needle):
    # Before, PyO3's OverflowError ("can't convert negative int to unsigned") named nothing.
    with pytest.raises(spacetime.SpacetimeError) as e:
        call()
    assert needle in str(e.value), str(e.value)


def test_documented_operation_errors(tmp_path, fixture_dir):
    d = fixture_dir("bar", 3)
    seq = spacetime.read_sequence(d)
    for call, needle in [
        (lambda: spacetime.operator(seq), "give exactly one of alpha and alpha_relative"),
        (lambda: spacetime.operator(seq, alpha=1, alpha_relative=1), "give exactly one of alpha and alpha_relative"),
        (lambda: spacetime.operator(seq, alpha=1, weights="cot"), 'weights must be "dec", "uniform"'),
        (lambda: spacetime.operator(seq, alpha=1, beta=2.0), 'beta applies only to weights="gaussian-temporal"'),
        (lambda: spacetime.operator(seq, alpha=1).block(0, 3), "block (0, 3) does not exist"),
        (lambda: spacetime.write_sequence(seq, d), "is the sequence directory"),
        (lambda: spacetime.write_sequence(seq, d / "new" / "..", force=True), "is the sequence directory"),
        (lambda: spacetime.write_sequence(seq, tmp_path / "o", "stl"), 'format must be "obj", "ply" or "off"'),
        (lambda: spacetime.write_sequence(seq, tmp_path / "o", names=["a.obj"] * 3), "would both be written as 'a.obj'"),
        (
            lambda: spacetime.write_sequence(seq, tmp_path / "o", "obj", names=["a.obj", "b.ply", "c.obj"]),
            "frame 1: 'b.ply' does not end in .obj: a file is read back by its extension",
        ),
        # Names that would read back in another order, or as one frame.
        (
            lambda: spacetime.write_sequence(seq, tmp_path / "o", names=["2.obj", "1.obj", "0.obj"]),
            "frame 1, '1.obj', would sort before frame 0, '2.obj'",
        ),
        (
            lambda: spacetime.write_sequence(seq, tmp_path / "o", names=["1.obj", "01.obj", "2.obj"]),
            "'1.obj' and '01.obj', which name one frame",
        ),
        (lambda: spacetime.export_gltf(seq, d / "0000.obj"), "refusing to overwrite an input"),
        (lambda: spacetime.render(seq, tmp_path / "r.png", columns=0), "columns must be 1 to 64"),
        # Beyond u32: an OverflowError naming no argument until 2026-12-25.
        (lambda: spacetime.render(seq, tmp_path / "r.png", size=2**40), "size must be 16 to 4096 pixels, got 1099511627776"),
        (lambda: spacetime.render(seq, tmp_path / "r.png", size=2**63), "got 9223372036854775808"),
        (lambda: spacetime.view(seq, ""), "path: the path is empty"),
        (lambda: spacetime.read_sequence(""), "path: the path is empty"),
        (
            lambda: spacetime.render(seq, tmp_path / "r.png", compare=spacetime.read_sequence(fixture_dir("bar", 4))),
            "compare: the compared sequence has 4 frames, the first 3",
        ),
        (lambda: spacetime.view(seq, d / "0001.obj"), "refusing to overwrite an input"),
        (lambda: spacetime.view(seq, tmp_path / "v.html", color="red"), 'color must be "displacement" or "none"'),
        (
            lambda: spacetime.view(seq, tmp_path / "v.html", compare=spacetime.read_sequence(fixture_dir("bar", 4))),
            "has 4 frames, the first 3",
        ),
        (lambda: spacetime.edit(seq, {"keyframe": 9, "handles": []}), "edit file: keyframe"),
        (lambda: spacetime.edit(seq, {"keyframe": 0, "tolerance": float("nan")}), "not an edit file's JSON"),
        (lambda: spacetime.edit(seq, 42), "edit must be a dict or a path"),
        # JSON text for a path: it was "cannot read {...}: no such file or directory".
        (lambda: spacetime.edit(seq, ' {"keyframe": 0}'), "this one is JSON text: give it as a dict (json.loads(text))"),
        (lambda: spacetime.Editor(seq, '{"keyframe": 0}'), "this one is JSON text"),
    ]:
        with pytest.raises(spacetime.SpacetimeError) as e:
            call()
        assert needle in str(e.value), str(e.value)
    # A dict's schema errors name the field and no position: the JSON made of the dict is
    # not the caller's to look at (it said "at line 1 column 61"). A file's keep theirs.
    bad = {"keyframe": 1, "handles": [{"select": {"vertices": [0]}, "translate": [0.1, 0, 0, 0]}]}
    for call, expected in [
        (lambda: spacetime.edit(seq, bad), "edit file: handles[0].translate: invalid length 4, expected an array of length 3"),
        (lambda: spacetime.Editor(seq, bad), "edit file: handles[0].translate: invalid length 4, expected an array of length 3"),
    ]:
        with pytest.raises(spacetime.SpacetimeError) as e:
            call()
        assert str(e.value) == expected, str(e.value)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(bad))
    for call, needle in [
        (lambda: spacetime.edit(seq, path), f"{path}: edit file: handles[0].translate: invalid length 4, expected an array of length 3 at line 1 column"),
    ]:
        with pytest.raises(spacetime.SpacetimeError) as e:
            call()
        assert needle in str(e.value), str(e.value)
    assert all((d / f"{k:04}.obj").is_file() for k in range(3))


def owner(a):
    """What finally owns `a`'s memory: the Rust buffer's container for arrays made in
    Rust (and views of them); `None` would mean numpy made its own copy."""
    while isinstance(a.base, np.ndarray):
        a = a.base
    return a.base


def test_no_copy_where_none_is_promised(fixture_dir):
    # A C-contiguous float64 / int64 argument is kept as it is; others are converted once.
    frames = np.random.default_rng(1).normal(size=(2, 3, 3))
    faces = np.array([[0, 1, 2]], dtype=np.int64)
    s = spacetime.Sequence(frames, faces)
    assert np.shares_memory(s.frames, frames) and np.shares_memory(s.faces, faces)
    assert not s.frames.flags.writeable
    converted = spacetime.Sequence(frames.astype(np.float32), faces.astype(np.int32))
    assert not np.shares_memory(converted.frames, frames) and converted.frames.dtype == np.float64
    # Arrays made in Rust are handed over as they are: numpy owns no copy of them.
    seq = spacetime.read_sequence(fixture_dir("bar", 2))
    for a in (seq.frames, seq.faces, seq.times):
        assert type(owner(a)).__name__ == "PySliceContainer"
    frames_out, _ = spacetime.edit(seq, {"keyframe": 0, "handles": [{"select": {"vertices": [0]}, "translate": [0.1, 0, 0]}]})
    assert type(owner(frames_out)).__name__ == "PySliceContainer"
    op = spacetime.operator(seq, alpha=1.0)
    w = op.stiffness
    assert w is op.stiffness, "built once, kept"
    assert w.indices.dtype == np.int32 and w.indptr.dtype == np.int32
    for a in (w.data, w.indices, w.indptr):
        assert type(owner(a)).__name__ == "PySliceContainer", "scipy kept Rust's buffer (at most a view of it)"


def grid_sequence(n, frames):
    """An n x n grid, its heights waving in time."""
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    faces = []
    idx = (i * n + j)[:-1, :-1].ravel()
    faces = np.concatenate([np.stack([idx, idx + n, idx + 1], 1), np.stack([idx + 1, idx + n, idx + n + 1], 1)])
    xy = np.stack([i.ravel(), j.ravel()], 1) / n
    pos = [np.column_stack([xy, 0.1 * np.sin(6 * xy[:, 0] + 0.3 * k) * np.cos(4 * xy[:, 1])]) for k in range(frames)]
    return spacetime.Sequence(np.stack(pos), faces)


def test_the_gil_is_released_during_a_long_call():
    seq = grid_sequence(120, 12)
    started = time.perf_counter()
    spacetime.operator(seq, alpha=1.0)
    one = time.perf_counter() - started
    done = threading.Event()

    def work():
        for _ in range(3):
            spacetime.operator(seq, alpha=1.0)
        done.set()

    t = threading.Thread(target=work)
    t.start()
    ticks, gap, last = 0, 0.0, time.perf_counter()
    while not done.is_set():
        ticks += 1
        now = time.perf_counter()
        gap, last = max(gap, now - last), now
    t.join()
    # Holding the GIL, one call would stall this loop for its whole duration.
    assert one > 0.05, f"a call of {one:.3f} s is too short to tell"
    assert ticks > 1000 and gap < 0.5 * one, f"{ticks} ticks, longest stall {gap:.3f} s, a call {one:.3f} s"
