"""Shared fixtures: the `spacetime` command (to compare against), generated sequences."""

import os
import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]


def _binary() -> pathlib.Path:
    given = os.environ.get("SPACETIME_BIN")
    candidates = [pathlib.Path(given)] if given else []
    candidates += [ROOT / "target" / "debug" / "spacetime", ROOT / "target" / "release" / "spacetime"]
    for c in candidates:
        if c.is_file():
            return c
    raise RuntimeError(
        "the spacetime binary is needed to compare against: build it (cargo build -p spacetime-cli) or set SPACETIME_BIN"
    )


@pytest.fixture(scope="session")
def cli():
    """Runs the `spacetime` command; returns the CompletedProcess."""
    binary = _binary()

    def run(*args, check=True):
        p = subprocess.run([str(binary), *map(str, args)], capture_output=True, text=True)
        if check and p.returncode != 0:
            raise AssertionError(f"spacetime {' '.join(map(str, args))}: {p.stderr}")
        return p

    return run


@pytest.fixture()
def fixture_dir(tmp_path, cli):
    """A generated sequence directory: `fixture_dir(name, frames)`."""

    def make(name="bending-bar", frames=4, fmt="obj"):
        out = tmp_path / f"{name}-{frames}-{fmt}"
        if out.exists():
            shutil.rmtree(out)
        cli("fixture", name, "--frames", frames, "--out", out, "--format", fmt)
        return out

    return make


class _Interrupted(Exception):
    """Raised by the tests' SIGINT handler, in place of KeyboardInterrupt."""


@pytest.fixture
def interrupted_after():
    """`interrupted_after(seconds, call)`: runs `call()` with a SIGINT sent to this
    process after `seconds` (from a timer thread); returns (whether the signal's
    exception ended it, the seconds it took). The handler raises its own exception, so
    a late signal fails the test, not the session."""
    import signal
    import threading
    import time

    def run(seconds, call):
        def handler(signum, frame):
            raise _Interrupted()

        old = signal.signal(signal.SIGINT, handler)
        timer = threading.Timer(seconds, lambda: os.kill(os.getpid(), signal.SIGINT))
        started = time.perf_counter()
        try:
            timer.start()
            try:
                call()
                stopped = False
            except _Interrupted:
                stopped = True
            return stopped, time.perf_counter() - started
        finally:
            timer.cancel()
            signal.signal(signal.SIGINT, old)

    return run
