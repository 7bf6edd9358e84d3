"""Figures of simulated pushes: the paper's Fig. "plots" and a rendered scene.

Rendering needs an OpenGL backend that works headless: MuJoCo's EGL (Mesa's
``libegl1``) or OSMesa (``libosmesa6``). :func:`render_scene` tries the
backend MuJoCo was imported with (``MUJOCO_GL``; the CLI picks an installed
one, :func:`pushsafe.sim.gl.choose_headless_gl`), then EGL and OSMesa in a
fresh interpreter, and returns the reason
when none works: an episode never fails because of rendering.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from .episode import Episode


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def episode_figure(ep: Episode, path: str | Path) -> Path:
    """The paper's Fig. "plots" for one episode: roll and force over time, and rotor thrusts.

    Top: measured roll against its reference. Middle: the force the board's
    F/T sensor measures along the normal against the statics' ``f_e``.
    Bottom: every rotor's thrust against the ``consistent`` prediction and
    the limits. The hold window over which the steady state is judged is shaded.
    """
    from .episode import HOLD_WINDOW

    plt = _pyplot()
    s = ep.series
    t = s.time
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 7.5), sharex=True)
    hold0 = t[-1] - HOLD_WINDOW if ep.f_e_measured is not None else None
    for k, ax in enumerate(axes):
        if hold0 is not None:
            lab = "hold window" if k == 0 else None
            ax.axvspan(hold0, t[-1], color="0.9", zorder=0, label=lab)
        ax.grid(True, alpha=0.3)
    sign = -1.0 if ep.beta_deg < 0 else 1.0
    ax = axes[0]
    ax.plot(t, sign * s.roll_deg, color="C0", lw=1.5, label="roll, measured")
    ax.plot(t, sign * s.roll_reference_deg, "--", color="k", lw=1.0, label="roll reference")
    ax.set_ylabel("roll (deg)")
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(
        f"beta0 = {ep.beta_deg:g} deg, phi0 = {ep.phi_deg:g} deg: {ep.outcome.value}", fontsize=11
    )
    ax = axes[1]
    ax.plot(t, s.f_e, color="C3", lw=1.5, label="f_e, F/T sensor")
    ax.axhline(ep.f_e_predicted, ls="--", color="k", lw=1.0, label="f_e, statics")
    ax.set_ylabel("normal force (N)")
    ax.legend(loc="lower right", fontsize=8)
    ax = axes[2]
    for i in range(s.thrust.shape[1]):
        c = f"C{i % 10}"
        # rotors with equal thrust overlap: the later ones are drawn thinner
        lw = max(2.6 - 0.5 * i, 0.8)
        ax.plot(t, s.thrust[:, i], color=c, lw=lw, label=f"rotor {i + 1}")
        ax.axhline(ep.rotor_thrust_predicted[i], color=c, ls=":", lw=1.0)
    limits = ""
    if ep.saturated_rotors:  # otherwise the limits would squash the steady state
        limits = "; solid black: T_min, T_max"
        for key in ("t_max_N", "t_min_N"):
            ax.axhline(ep.details[key], color="k", lw=1.2, alpha=0.6)
    ax.set_ylabel("rotor thrust (N)")
    ax.set_xlabel("time (s)")
    ax.legend(loc="lower right", fontsize=8, ncol=min(4, s.thrust.shape[1]))
    ax.text(
        0.01,
        0.95,
        "dotted: consistent allocation" + limits,
        transform=ax.transAxes,
        fontsize=8,
        va="top",
    )
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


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
    plt = _pyplot()
    plt.imsave(path, img)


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
            cmd = [sys.executable, "-m", "pushsafe.sim.plots", str(xp), str(qp), str(path)]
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
