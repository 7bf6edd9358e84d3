"""Choosing MuJoCo's OpenGL backend for headless use, before mujoco is imported."""

from __future__ import annotations

import os
import sys


def choose_headless_gl() -> str | None:
    """Set ``MUJOCO_GL`` to a headless backend whose library is installed, if none is set.

    MuJoCo reads ``MUJOCO_GL`` when it is imported, and naming a backend whose
    library is missing makes the import itself fail. So only a backend that is
    there is named: EGL (Mesa's ``libegl1``), else OSMesa (``libosmesa6``); with
    neither, nothing is set and scene images are skipped later. Does nothing
    once mujoco is imported or when the user set ``MUJOCO_GL``.

    Returns the backend in force (``None`` if none).
    """
    if "MUJOCO_GL" in os.environ or "mujoco" in sys.modules:
        return os.environ.get("MUJOCO_GL")
    from ctypes.util import find_library

    for backend, lib in (("egl", "EGL"), ("osmesa", "OSMesa")):
        if find_library(lib):
            os.environ["MUJOCO_GL"] = backend
            return backend
    return None
