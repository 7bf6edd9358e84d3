"""The controllers a push can be flown with, by name: the one registry.

Every command that flies episodes takes ``--controller NAME`` (``simulate``,
``campaign``, ``sweep`` with the ``sim`` backend) and every library runner a name
or an entry (:func:`pushsafe.sim.episode.run_episode`,
:func:`pushsafe.sim.rollout.plan_episode`, the executor of a campaign, the ``sim``
sweep backend). A name is

* a key of :data:`CONTROLLERS`: ``interaction`` (the default: the paper's law,
  :class:`~pushsafe.sim.control.InteractionController`, with its batched form) or
  ``hold`` (the template to copy, :class:`~pushsafe.sim.controller_template.HoldController`:
  holds the stand-off point, never pushes);
* or ``MODULE:NAME``: a class (or function) importable from ``MODULE`` whose call
  with no arguments makes a fresh :class:`~pushsafe.sim.control.Controller` (it reads
  its case from ``reset(scene, platform, control_dt)``), or a
  :class:`ControllerEntry` there. A sweep's worker processes import it again, so the
  module must be importable there too (installed, or on ``PYTHONPATH``).

To add a controller by name: one :class:`ControllerEntry` in :data:`CONTROLLERS`
(or :func:`register_controller` at run time). Only a controller with a vectorised
form (``batched``) flies on the sweep's batched path; a sweep with any other flies
its episodes one by one (same rows, slower).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..errors import PushsafeError
from .control import Controller, InteractionController
from .result import EpisodeConfig

__all__ = [
    "CONTROLLERS",
    "DEFAULT_CONTROLLER",
    "ControllerEntry",
    "controller_factory",
    "get_controller",
    "register_controller",
]

#: The controller a push is flown with unless told otherwise.
DEFAULT_CONTROLLER = "interaction"


@dataclass(frozen=True)
class ControllerEntry:
    """One controller by name.

    Attributes
    ----------
    name : str
        What ``--controller`` takes.
    make : callable
        ``make(phi_ref, config) -> Controller``: a fresh controller for one flight of a
        push whose roll reference is ``phi_ref`` (rad, magnitude) with the timing
        ``config`` (:class:`~pushsafe.sim.result.EpisodeConfig`: switch time, ramp).
    summary : str
        In words, for ``--help``.
    batched : bool
        Whether :func:`~pushsafe.sim.rollout.run_batch` flies it (a vectorised form).
    """

    name: str
    make: Callable[[float, EpisodeConfig], Controller]
    summary: str
    batched: bool = False

    def factory(self, phi_ref: float, config: EpisodeConfig) -> Callable[[], Controller]:
        """The zero-argument factory an :class:`~pushsafe.sim.rollout.EpisodePlan` holds."""

        def make() -> Controller:
            return self.make(phi_ref, config)

        return make


def _interaction(phi_ref: float, config: EpisodeConfig) -> Controller:
    return InteractionController(phi_ref, config.t_switch, config.t_ramp)


def _hold(phi_ref: float, config: EpisodeConfig) -> Controller:
    from .controller_template import HoldController

    return HoldController()


#: Every controller known by name.
CONTROLLERS: dict[str, ControllerEntry] = {
    e.name: e
    for e in (
        ControllerEntry(
            "interaction",
            _interaction,
            "the paper's interaction control (position to the stand-off, then attitude)",
            batched=True,
        ),
        ControllerEntry(
            "hold", _hold, "the template: holds the stand-off point, level, never pushes"
        ),
    )
}


def register_controller(entry: ControllerEntry) -> ControllerEntry:
    """Add ``entry`` to :data:`CONTROLLERS` (replacing one of its name); returns it."""
    if not entry.name or ":" in entry.name:
        raise PushsafeError(
            f"controller = {entry.name!r}: a registered name is a plain word (no ':')",
            param="controller",
        )
    CONTROLLERS[entry.name] = entry
    return entry


def _unknown(name: str, why: str) -> PushsafeError:
    return PushsafeError(
        f"controller = {name!r}: {why}; known: {', '.join(CONTROLLERS)}, or MODULE:NAME "
        "(a Controller class to import)",
        param="controller",
    )


def get_controller(name: str | ControllerEntry) -> ControllerEntry:
    """The :class:`ControllerEntry` of ``name`` (a key of :data:`CONTROLLERS` or ``MODULE:NAME``).

    Raises
    ------
    PushsafeError
        One line naming the known controllers (``param="controller"``): an unknown
        name, a module that does not import, a name it lacks, or something that is
        no controller class (no ``reset`` and ``update``).
    """
    if isinstance(name, ControllerEntry):
        return name
    text = str(name).strip()
    if text in CONTROLLERS:
        return CONTROLLERS[text]
    if ":" not in text:
        raise _unknown(text, "unknown")
    module, _, attr = text.partition(":")
    try:
        obj: Any = getattr(importlib.import_module(module), attr)
    except ImportError as exc:
        raise _unknown(text, f"module {module!r} cannot be imported ({exc})") from None
    except AttributeError:
        raise _unknown(text, f"module {module!r} has no {attr!r}") from None
    if isinstance(obj, ControllerEntry):
        return obj
    if isinstance(obj, type) and not all(
        callable(getattr(obj, m, None)) for m in ("reset", "update")
    ):
        raise _unknown(text, f"{attr} has no reset() and update(): not a Controller")
    if not callable(obj):
        raise _unknown(text, f"{attr} is not a Controller class")

    def make(phi_ref: float, config: EpisodeConfig) -> Controller:
        return obj()

    return ControllerEntry(text, make, f"{attr} from {module}")


def controller_factory(
    controller: str | ControllerEntry | Callable[[], Controller] | None,
    phi_ref: float,
    config: EpisodeConfig,
) -> Callable[[], Controller]:
    """A zero-argument factory of fresh controllers for one push.

    ``controller`` is a name or an entry (:func:`get_controller`), a factory already
    (a controller class, say: returned as it is), or None: :data:`DEFAULT_CONTROLLER`.
    """
    if controller is None:
        controller = DEFAULT_CONTROLLER
    if isinstance(controller, (str, ControllerEntry)):
        return get_controller(controller).factory(phi_ref, config)
    return controller
