"""The Python examples of docs/python.md and README.md run as they are written: in
order, in one namespace, from a working directory beside the data (`../shared/data`,
as from the repository root), with `frames/` and `edit.json` standing for the reader's
own sequence and edit file. An example that stopped working (in 2026-12-25's docs, an
edit whose handle selected no vertex of horse-gallop, and a scipy eigensolve that ran
for over 10 minutes) fails here, naming its block."""

import json
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]
SHARED = ROOT.parent / "shared"
HORSE = SHARED / "data" / "sequences" / "horse-gallop"

# The reader's edit file: the hoof that docs/python.md's dict edit lifts, on frame 10.
EDIT = {
    "keyframe": 10,
    "window": [6, 14],
    "alpha_relative": 1.0,
    "handles": [
        {"select": {"sphere": {"center": [0.13, -0.01, -0.13], "radius": 0.05}}, "translate": [0.0, 0.05, 0.0]}
    ],
}


def python_blocks(path: pathlib.Path):
    """The fenced ```python blocks of a Markdown file, in order."""
    return re.findall(r"^```python\n(.*?)^```", path.read_text(encoding="utf-8"), re.S | re.M)


def run_blocks(doc: str, tmp_path: pathlib.Path, monkeypatch) -> dict:
    if not HORSE.is_dir():
        pytest.skip("../shared/data is absent")
    blocks = python_blocks(ROOT / doc)
    assert blocks, f"{doc} has no python example"
    work = tmp_path / "work"
    work.mkdir()
    (tmp_path / "shared").symlink_to(SHARED)
    (work / "frames").symlink_to(HORSE)
    (work / "edit.json").write_text(json.dumps(EDIT))
    monkeypatch.chdir(work)
    namespace: dict = {}
    for i, code in enumerate(blocks, 1):
        try:
            exec(compile(code, f"{doc}, python block {i}", "exec"), namespace)
        except Exception as e:
            raise AssertionError(f"{doc}, python block {i} fails:\n{code}") from e
    return namespace


def test_the_examples_of_docs_python_md_run(tmp_path, monkeypatch):
    ns = run_blocks("docs/python.md", tmp_path, monkeypatch)
    work = tmp_path / "work"
    for written in ["edited", "copy", "anim.glb", "film.png", "view.html"]:
        assert (work / written).exists(), written
    # The dict edit lifted the hoof on its key frame and left the frames outside its
    # window as they were.
    seq, frames = ns["seq"], ns["frames"]
    assert frames.shape == seq.frames.shape
    assert (frames[:6] == seq.frames[:6]).all() and (frames[15:] == seq.frames[15:]).all()
    assert ns["smoothed"].shape == seq.frames.shape and ns["noisy"].frames.shape == seq.frames.shape
    values = ns["values"]
    assert len(values) == 6 and (values[1:] > values[:-1]).all()


def test_the_python_example_of_the_readme_runs(tmp_path, monkeypatch):
    ns = run_blocks("README.md", tmp_path, monkeypatch)
    assert (tmp_path / "work" / "edited").is_dir()
    assert ns["frames"].shape == ns["seq"].frames.shape
