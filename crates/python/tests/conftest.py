"""Shared helpers of the dfacs Python tests: the real `dfacs` binary (the
CLI the package must agree with), run on the same scenarios."""

import os
import signal
import subprocess
import threading
import time

import pytest


def dfacs_binary():
    """The CLI binary: $DFACS_BIN (tests/python.rs sets it to the one cargo
    built), else target/release/dfacs of this checkout."""
    path = os.environ.get("DFACS_BIN")
    if not path:
        root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        target = os.environ.get("CARGO_TARGET_DIR", os.path.join(root, "target"))
        path = os.path.join(target, "release", "dfacs")
    return path


@pytest.fixture(scope="session")
def cli():
    """Runs the dfacs binary with arguments; returns the completed process
    (stdout and stderr as text); fails on a non-zero exit."""
    path = dfacs_binary()
    if not os.access(path, os.X_OK):
        pytest.fail(f"the dfacs binary is not at {path}: build it (cargo build --release) or set DFACS_BIN")

    def run(*args, check=True):
        done = subprocess.run([path, *args], capture_output=True, text=True)
        if check and done.returncode != 0:
            pytest.fail(f"dfacs {' '.join(args)} exited {done.returncode}: {done.stderr}")
        return done

    return run


@pytest.fixture
def ctrl_c():
    """`ctrl_c(after_s, call)` runs `call` with a SIGINT (Ctrl-C) sent to
    this process `after_s` seconds in; `call` must raise KeyboardInterrupt,
    and after the signal. Returns (seconds from the signal to the raise,
    seconds the whole call took)."""

    def run(after_s, call):
        sent = []

        def interrupt():
            sent.append(time.perf_counter())
            os.kill(os.getpid(), signal.SIGINT)

        timer = threading.Timer(after_s, interrupt)
        begin = time.perf_counter()
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            call()
        stopped = time.perf_counter()
        timer.join()
        assert sent, "the call ended before the signal"
        return stopped - sent[0], stopped - begin

    return run
