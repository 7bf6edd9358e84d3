"""A template for a new log format: a minimal, working reader to copy.

A log reader is a class with the methods of :class:`~.sources.LogSource`: ``name``,
``attitude()``, ``motors(n_rotors)``, ``utc_offset()``, ``health()`` and
``check_coverage(t, t0, t1)``, each returning the containers of :mod:`.series`
(:class:`~.series.Attitude`, :class:`~.series.Motors`) on the file's own clock.
Everything downstream (time alignment, contact and hover windows, validation)
works on those, so a reader needs nothing else. This one reads a NumPy ``.npz``
file, as a lab's own logger might save it:

======== ============== ==============================================
array    shape          meaning
======== ============== ==============================================
``t``    ``(N,)``       time, s, non-decreasing
``quat`` ``(N, 4)``     body-to-world quaternion ``w, x, y, z``
``u``    ``(N, n)``     normalised rotor commands 0..1 (optional)
======== ============== ==============================================

To add a format: copy this file, read your file in ``__init__`` (refusing what is
wrong with one :class:`~pushsafe.errors.InputFileError` line naming the file), fill
in the methods, and pass an instance wherever a source is taken::

    v = validate_logs("ft.bag", NpzSource("flight.npz"), "my.toml", 60.0)
    w = find_flight_windows(read_wrench("ft.bag"), NpzSource("flight.npz"), platform)

For the command line to open it by file kind, add a branch for its suffix in
:func:`.sources.open_source`.
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputFileError
from .series import Attitude, Motors

__all__ = ["NpzSource"]


class NpzSource:
    """Attitude (and rotor commands) from a NumPy ``.npz`` file: a :class:`~.sources.LogSource`.

    Parameters
    ----------
    path
        The ``.npz`` file with ``t``, ``quat`` and optionally ``u`` (see the module docstring).

    Raises
    ------
    InputFileError
        The file is missing or not an ``.npz``, an array is missing, has the wrong
        shape or a non-finite value, or the time goes backwards.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            with np.load(self.path, allow_pickle=False) as data:
                raw = {k: data[k] for k in ("t", "quat", "u") if k in data.files}
                found = ", ".join(sorted(data.files)) or "nothing"
        except (OSError, ValueError, zipfile.BadZipFile) as exc:
            raise InputFileError(f"{self.path}: not a readable .npz file ({exc})") from None
        for key in ("t", "quat"):
            if key not in raw:
                raise InputFileError(f"{self.path}: no array {key!r} (found: {found})")
        arrays = {}
        for key, a in raw.items():
            try:
                arrays[key] = np.asarray(a, dtype=float)
            except (TypeError, ValueError):
                raise InputFileError(f"{self.path}: {key!r} is not numeric") from None
            if not np.all(np.isfinite(arrays[key])):
                raise InputFileError(f"{self.path}: {key!r} holds a non-finite value")
        t, quat, u = arrays["t"], arrays["quat"], arrays.get("u")
        if t.ndim != 1 or t.size < 2:
            raise InputFileError(f"{self.path}: 't' must be 1-D with 2 or more samples")
        if np.any(np.diff(t) < 0):
            raise InputFileError(f"{self.path}: 't' goes backwards")
        for key, a, cols in (("quat", quat, 4), ("u", u, None)):
            if a is None:
                continue
            if a.ndim != 2 or a.shape[0] != t.size or (cols is not None and a.shape[1] != cols):
                want = f"({t.size}, {cols or 'n'})"
                raise InputFileError(f"{self.path}: {key!r} has shape {a.shape}, expected {want}")
        self._t, self._quat, self._u = t, quat, u

    @property
    def name(self) -> str:
        """The file read."""
        return str(self.path)

    def attitude(self) -> Attitude:
        """The attitude, on the file's clock."""
        return Attitude(self._t, self._quat, f"{self.path}:quat")

    def motors(self, n_rotors: int) -> Motors | None:
        """The rotor commands, or None without ``u``; fewer than ``n_rotors`` channels: refused."""
        if self._u is None:
            return None
        if self._u.shape[1] < n_rotors:
            raise InputFileError(
                f"{self.path}: 'u' has {self._u.shape[1]} channel(s), the platform has "
                f"{n_rotors} rotors"
            )
        return Motors(self._t, self._u, f"{self.path}:u")

    def utc_offset(self) -> float | None:
        """Unknown for this format: None (the clock offset then comes from the time ranges)."""
        return None

    def health(self) -> dict[str, Any]:
        """No file-health information in this format: ``{}``."""
        return {}

    def check_coverage(self, t: np.ndarray, t0: float, t1: float) -> None:
        """Nothing beyond the validator's own coverage check: the file is read whole."""
