"""Rotations and roll angles: one home, one documented sign convention.

Quaternions are Hamilton ``(w, x, y, z)``, body to world (MuJoCo's ``qpos[3:7]``,
PX4's ``vehicle_attitude.q`` after the FRD/NED to FLU/ENU change). The world
frame has ``y`` horizontal towards the surface and ``z`` up (``docs/model.md``);
the body frame has ``x`` along the contact line, ``y`` towards the surface,
``z`` up.

Two roll angles are in use, and they differ in sign:

* :func:`quat_to_roll`: the standard roll, the rotation about body ``x``
  (positive turns body ``y`` towards world ``z``). Flight logs report this.
* :func:`tilt_towards_surface`: the angle by which body ``z`` leans towards world
  ``+y`` (the surface) in the push plane. This is the paper's ``phi`` for a push
  on the ``+y`` side. For a pure roll ``r`` about ``x``, ``tilt = -r``.

Every function takes scalars or arrays (components broadcast), so the scalar
control law and the vectorised judge share one code.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "quat_multiply",
    "quat_to_matrix",
    "quat_to_roll",
    "rot_x",
    "roll_to_quat",
    "rotation_entries",
    "tilt_towards_surface",
]


def rotation_entries(w, x, y, z) -> tuple:
    """The nine entries ``r00, r01, ..., r22`` of the rotation of a unit quaternion.

    Works on floats (the scalar controller) and on arrays (one entry per
    quaternion). The quaternion must be normalised.
    """
    return (
        1 - 2 * (y * y + z * z),
        2 * (x * y - w * z),
        2 * (x * z + w * y),
        2 * (x * y + w * z),
        1 - 2 * (x * x + z * z),
        2 * (y * z - w * x),
        2 * (x * z - w * y),
        2 * (y * z + w * x),
        1 - 2 * (x * x + y * y),
    )


def quat_to_matrix(quat) -> np.ndarray:
    """Rotation matrices of unit quaternions.

    Parameters
    ----------
    quat : array_like, shape ``(..., 4)``
        ``w, x, y, z``, normalised.

    Returns
    -------
    ndarray, shape ``(..., 3, 3)``

    Examples
    --------
    >>> np.round(quat_to_matrix([np.cos(0.25), np.sin(0.25), 0, 0]) @ [0, 0, 1], 6)
    array([ 0.      , -0.479426,  0.877583])
    """
    q = np.asarray(quat, dtype=float)
    e = rotation_entries(q[..., 0], q[..., 1], q[..., 2], q[..., 3])
    return np.stack(e, axis=-1).reshape(q.shape[:-1] + (3, 3))


def quat_to_roll(quat) -> np.ndarray:
    """Standard roll (rad) about body ``x`` of body-to-world quaternions.

    Parameters
    ----------
    quat : array_like, shape ``(..., 4)``
        ``w, x, y, z`` (need not be normalised).

    Returns
    -------
    ndarray, shape ``(...)``
        Roll in ``(-pi, pi]``, rad.

    Examples
    --------
    >>> float(np.round(quat_to_roll(roll_to_quat(0.3)), 12))
    0.3
    """
    q = np.asarray(quat, dtype=float)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        q = q / n
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))


def tilt_towards_surface(quat) -> np.ndarray:
    """Angle (rad) by which body ``z`` leans towards world ``+y`` (the surface).

    The arctangent of body ``z``'s world ``y`` over its world ``z`` component:
    for a pure roll ``r`` about ``x`` this is ``-r`` (see the module docstring).

    Examples
    --------
    >>> float(np.round(tilt_towards_surface(roll_to_quat(-0.2)), 12))
    0.2
    """
    q = np.asarray(quat, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.arctan2(2 * (y * z - w * x), 1 - 2 * (x * x + y * y))


def quat_multiply(a, b) -> np.ndarray:
    """Hamilton product ``a b`` of quaternions ``(w, x, y, z)``, broadcast over ``(..., 4)``.

    >>> quat_multiply(roll_to_quat(0.1), roll_to_quat(0.2)).round(12).tolist() == (
    ...     roll_to_quat(0.3).round(12).tolist())
    True
    """
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def roll_to_quat(roll) -> np.ndarray:
    """Quaternions ``(w, x, y, z)`` of pure rolls (rad) about body ``x``, shape ``(..., 4)``."""
    r = np.asarray(roll, dtype=float)
    out = np.zeros(r.shape + (4,))
    out[..., 0] = np.cos(r / 2)
    out[..., 1] = np.sin(r / 2)
    return out


def rot_x(angle) -> np.ndarray:
    """Rotation matrix about ``x`` by ``angle`` (rad), shape ``(3, 3)``."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
