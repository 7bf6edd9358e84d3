"""Helpers of the tests that start ``pushsafe`` in a process and stop it (Ctrl-C, kill -9)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path


def start(*argv: str, cwd: Path | None = None) -> subprocess.Popen:
    """``python -m pushsafe ARGV`` in its own process group, as a terminal's foreground job."""
    return subprocess.Popen(
        [sys.executable, "-m", "pushsafe", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=cwd,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def group(pgid: int) -> list[int]:
    """Live processes of the process group ``pgid`` (zombies excluded; reads /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            found.append(int(stat.parent.name))
    return found


def wait_for(what: Callable[[], bool], proc: subprocess.Popen, timeout: float = 120.0) -> None:
    """Wait until ``what()`` holds, failing if ``proc`` ends first or time runs out."""
    deadline = time.monotonic() + timeout
    while not what():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.02)


def wait_until_empty(pgid: int, timeout: float = 10.0) -> list[int]:
    """Wait (a while) for the group to be gone; what is still alive."""
    deadline = time.monotonic() + timeout
    while group(pgid) and time.monotonic() < deadline:
        time.sleep(0.1)
    return group(pgid)
