"""Many clips with dask.distributed (a LocalCluster of worker processes): the example's
pipeline gives, per clip, exactly what the same calls give in this process."""

import json
import pathlib
import sys

import numpy as np
import pytest

import spacetime

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"


def test_clips_are_edited_in_parallel_tasks(tmp_path, fixture_dir, monkeypatch):
    distributed = pytest.importorskip("dask.distributed")
    monkeypatch.syspath_prepend(str(EXAMPLES))
    monkeypatch.setenv("PYTHONPATH", str(EXAMPLES) + ":" + ":".join(sys.path))
    import batch_with_dask

    clips = []
    for name in ("bar", "bending-bar", "twisting-cylinder"):
        d = fixture_dir(name, 4)
        clips.append(str(d))
    edit = {"keyframe": 3, "tolerance": 1e-4, "handles": [{"select": {"vertices": [0, 1]}, "translate": [0.2, 0.0, 0.1]}]}
    out = tmp_path / "edited"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            rows = batch_with_dask.process_all(client, clips, str(out), edit)
            workers = {w for w in client.run(lambda: __import__("os").getpid()).values()}
    assert len(workers) == 2
    assert [r["clip"] for r in rows] == [pathlib.Path(c).name for c in clips]
    for clip, row in zip(clips, rows):
        seq = spacetime.read_sequence(clip)
        op = spacetime.operator(seq, alpha_relative=1.0)
        frames, report = spacetime.edit(seq, dict(edit, alpha=op.alpha))
        written = spacetime.read_sequence(out / pathlib.Path(clip).name)
        assert np.array_equal(np.asarray(written.frames), frames), clip
        assert row["iterations"] == report["iterations"] and row["converged"] == report["converged"]
        assert written.file_names == seq.file_names
