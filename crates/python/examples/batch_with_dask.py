"""Edit many clips at once with dask.distributed: one clip is one task, no shared state.

Each task runs ``read_sequence -> operator -> edit -> write_sequence`` on one clip
directory. The same code scales from a laptop to a cluster: give ``--scheduler`` the
address of a running ``dask scheduler`` (workers started with ``dask worker ADDRESS``
on each machine, with this file importable there), or leave it out for a local
cluster of one worker process per core.

    python batch_with_dask.py clips/ edited/ edit.json [--scheduler tcp://host:8786]

``clips/`` holds one sequence directory per clip; ``edited/<clip>/`` receives each
result under the input's file names, and a summary line per clip is printed.
"""

from __future__ import annotations

import argparse
import json
import os
from typing import Any, Dict, List

import spacetime


def process_clip(src: str, dst: str, edit: Dict[str, Any], alpha_relative: float = 1.0) -> Dict[str, Any]:
    """One clip: read it, build its operator, edit it, write the result to ``dst``."""
    seq = spacetime.read_sequence(src)
    op = spacetime.operator(seq, alpha_relative=alpha_relative)
    frames, report = spacetime.edit(seq, dict(edit, alpha=op.alpha))
    edited = spacetime.Sequence(frames, seq.faces, seq.times)
    written = spacetime.write_sequence(edited, dst, names=seq.file_names)
    return {
        "clip": os.path.basename(os.path.normpath(src)),
        "frames": len(written),
        "alpha": op.alpha,
        "iterations": report["iterations"],
        "converged": report["converged"],
        "energy": report["energy"][-1],
    }


def process_all(client: Any, clips: List[str], out_root: str, edit: Dict[str, Any]) -> List[Dict[str, Any]]:
    """Every clip as its own task on ``client`` (a ``dask.distributed.Client``)."""
    dsts = [os.path.join(out_root, os.path.basename(os.path.normpath(c))) for c in clips]
    futures = client.map(process_clip, clips, dsts, edit=edit, pure=False)
    return client.gather(futures)


def main() -> None:
    from dask.distributed import Client, LocalCluster

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("clips")
    p.add_argument("out")
    p.add_argument("edit")
    p.add_argument("--scheduler", help="address of a running dask scheduler (default: a local cluster)")
    a = p.parse_args()
    with open(a.edit) as f:
        edit = json.load(f)
    clips = sorted(os.path.join(a.clips, d) for d in os.listdir(a.clips) if os.path.isdir(os.path.join(a.clips, d)))
    if a.scheduler:
        client = Client(a.scheduler)
    else:
        client = Client(LocalCluster(threads_per_worker=1))
    with client:
        for row in process_all(client, clips, a.out, edit):
            print(json.dumps(row))


if __name__ == "__main__":
    main()
