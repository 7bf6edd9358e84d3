"""Sweep backends: what decides each episode's outcome, as a registry.

A backend is any object with the :class:`Backend` protocol. Each registered
one declares its settings (:meth:`Backend.options`, stored in ``sweep.json``
so ``--resume`` can refuse a change), its checks of a sweep before anything
runs (:meth:`Backend.check`), its default chunk size and the row columns it
adds to the ones every backend writes (:func:`base_row`).
The CLI's ``--backend`` choices are :data:`BACKENDS`' keys.

To add a backend: a module here with a class following :class:`Backend` and a
``from_settings`` class method, and one :class:`BackendEntry` in
:data:`BACKENDS`.

- ``sim`` (:mod:`.sim`): every episode flown in MuJoCo (needs ``pushsafe[sim]``).
- ``static`` (:mod:`.static`): the perturbed quasi-static equilibrium (fast; no dynamics).
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

from ...errors import PushsafeError, require
from ...platform import Platform
from ...sampling import Sample, Task, Uncertainty

if TYPE_CHECKING:  # pragma: no cover
    from ..spec import Spec

__all__ = ["BACKENDS", "Backend", "BackendEntry", "base_row", "make_backend"]


class Backend(Protocol):
    """Runs a chunk of tasks and returns one row (a dict) per task."""

    #: Registry name, written into every row and ``sweep.json``.
    name: str
    #: Episodes per chunk (one Parquet file) when the user gives none.
    default_chunk: int
    #: Columns each row has beyond :func:`base_row`'s.
    columns: tuple[str, ...]

    def options(self) -> dict[str, Any]:
        """Settings that change the rows (stored in ``sweep.json``)."""
        ...

    def check(self, spec: Spec) -> None:
        """Raise a :class:`~pushsafe.errors.PushsafeError` if the sweep cannot run (before work)."""
        ...

    def run(
        self, platform: Platform, uncertainty: Uncertainty, tasks: Sequence[Task], seed: int
    ) -> list[dict[str, Any]]:
        """One row per task, in the order of ``tasks``."""
        ...


@dataclass(frozen=True)
class BackendEntry:
    """One registered backend: where its class lives and what it needs."""

    name: str
    module: str
    cls: str
    summary: str
    extra: str | None = None
    requires: str | None = None

    def load(self) -> type:
        """Import the backend's class (and its optional dependency, with a clear message)."""
        if self.requires:
            require(self.requires, self.extra or "sim")
        return getattr(importlib.import_module(self.module, __name__), self.cls)


#: Every backend the sweep knows, by name.
BACKENDS: dict[str, BackendEntry] = {
    e.name: e
    for e in (
        BackendEntry("sim", ".sim", "SimBackend", "flies each episode in MuJoCo", "sim", "mujoco"),
        BackendEntry("static", ".static", "StaticBackend", "the perturbed statics (fast)"),
    )
}


def make_backend(name: str, **settings: Any) -> Backend:
    """The backend ``name`` built from ``settings`` (each backend takes the ones it knows).

    Parameters
    ----------
    name
        A key of :data:`BACKENDS`.
    settings
        ``model``, ``duration``, ``batched``, ...: passed to the class's
        ``from_settings``, which ignores the ones it does not use.
    """
    if name not in BACKENDS:
        raise PushsafeError(
            f"backend {name!r} is unknown; allowed: {', '.join(BACKENDS)}", param="backend"
        )
    return BACKENDS[name].load().from_settings(**settings)


def base_row(task: Task, seed: int, values: Sample, backend: str) -> dict[str, Any]:
    """The columns every backend writes first: the task, the seed and the sampled values.

    Parameters
    ----------
    task
        The episode.
    seed
        The run's seed.
    values
        The sampled uncertain quantities.
    backend
        The backend's registry name.
    """
    row: dict[str, Any] = {
        "beta_deg": float(task.beta_deg),
        "phi_deg": float(task.phi_deg),
        "sample": int(task.sample),
        "seed": int(seed),
        "backend": backend,
    }
    row.update((k, float(x)) for k, x in values.as_dict().items())
    return row
