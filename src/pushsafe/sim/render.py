"""Headless rendering of a simulated scene, and the choice of MuJoCo's OpenGL backend.

Rendering needs an OpenGL backend that works headless: MuJoCo's EGL (Mesa's
``libegl1``) or OSMesa (``libosmesa6``). :func:`choose_headless_gl` names an
installed one before mujoco is imported; :func:`render_scene` tries the
backend MuJoCo was imported with, then EGL and OSMesa in a fresh interpreter,
and returns the reason when none works: an episode never fails because of
rendering.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["choose_headless_gl", "render_scene"]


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


def _render(xml: str, qpos: np.ndarray, path: Path, width: int, height: int) -> None:
    import mujoco

    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_forward(m, d)
    r = mujoco.Renderer(m, height, width)
    try:
        r.update_scene(d, camera="oblique")
        img = r.render()
    finally:
        r.close()
    # matplotlib's image writer alone (what pyplot.imsave calls): no figure, no backend,
    # and nothing of pushsafe.viz, which sits above the simulator
    from matplotlib.image import imsave

    imsave(path, img, format="png")


def render_scene(
    xml: str, qpos: np.ndarray, path: str | Path, width: int = 960, height: int = 720
) -> str | None:
    """Render the scene at ``qpos`` to a PNG; return ``None``, or why it could not.

    Parameters
    ----------
    xml
        The scene's MJCF.
    qpos
        Joint positions to show (the vehicle in contact, usually).
    path
        The PNG to write.
    """
    path = Path(path)
    notes = []
    current = os.environ.get("MUJOCO_GL", "")
    # in this process only with a chosen backend or a display (else GLFW just warns)
    if current or os.environ.get("DISPLAY"):
        try:
            _render(xml, qpos, path, width, height)
            return None
        except Exception as exc:  # noqa: BLE001 - any GL failure means "no image"
            notes.append(f"{current or 'glfw'}: {type(exc).__name__}: {exc}")
    # a backend is chosen when mujoco is imported: try the headless ones in a fresh interpreter
    with tempfile.TemporaryDirectory() as tmp:
        xp, qp = Path(tmp) / "scene.xml", Path(tmp) / "qpos.npy"
        xp.write_text(xml)
        np.save(qp, np.asarray(qpos))
        for backend in ("egl", "osmesa"):
            if backend == current:
                continue
            env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
            cmd = [sys.executable, "-m", "pushsafe.sim.render", str(xp), str(qp), str(path)]
            cmd += [str(width), str(height)]
            try:
                res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
            except (OSError, subprocess.TimeoutExpired) as exc:
                notes.append(f"{backend}: {exc}")
                continue
            if res.returncode == 0 and path.is_file():
                return None
            notes.append(f"{backend}: {(res.stderr.strip().splitlines() or ['failed'])[-1]}")
    return "; ".join(notes)


def _main(argv: list[str]) -> int:  # pragma: no cover - run in a subprocess
    xml = Path(argv[0]).read_text()
    qpos = np.load(argv[1])
    _render(xml, qpos, Path(argv[2]), int(argv[3]), int(argv[4]))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(_main(sys.argv[1:]))
