"""Exceptions raised by pushsafe.

Every error a user can cause derives from :class:`PushsafeError`, itself a
``ValueError``, so callers can catch the built-in and the CLI turns each into
one line on stderr with exit code 2.
"""

from __future__ import annotations

import re

__all__ = [
    "SWITCH",
    "DomainError",
    "InputFileError",
    "MissingExtraError",
    "OutputError",
    "PlatformError",
    "PushsafeError",
    "require",
    "without_switches",
]

#: A library switch as a message offers it: ``force=True`` (the CLI names its flag instead).
SWITCH = r"\b([a-z][a-z0-9_]*)=True\b"


class PushsafeError(ValueError):
    """Base class of every input or domain error pushsafe raises.

    Parameters
    ----------
    message
        One line saying what is wrong, naming the input.
    param
        The library parameter the error is about (``"duration"``, ``"seed"``,
        ``"out"``), or ``None``. The library speaks parameter names; the CLI maps
        ``param`` to its option (``--duration``) when it prints the error.
    """

    def __init__(self, message: str = "", *, param: str | None = None) -> None:
        super().__init__(message)
        self.param = param


class PlatformError(PushsafeError):
    """A platform description (TOML file or arguments) is invalid."""


class DomainError(PushsafeError):
    """An operating point lies outside the model's domain.

    The domain is ``0 < beta0 <= 90 deg`` and ``0 <= phi0 < beta0``, with
    ``beta``, ``phi`` and ``alpha = beta - phi`` of one sign.
    """


class InputFileError(PushsafeError):
    """An input file (cases, zone table, outcomes, log) cannot be used."""


class OutputError(PushsafeError):
    """An output file or folder cannot be written (read-only, full, a folder where a file is
    wanted); nothing was left half-written."""


class MissingExtraError(PushsafeError, ImportError):
    """An optional dependency is not installed; the message names the extra."""


def require(module: str, extra: str):
    """Import an optional dependency or raise a clear :class:`MissingExtraError`.

    Parameters
    ----------
    module
        Name of the module to import (``"mujoco"``).
    extra
        The pushsafe extra that installs it (``"sim"``).
    """
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise MissingExtraError(
            f"{module} is not installed: install it with pip install 'pushsafe[{extra}]'"
        ) from exc


def without_switches(message: str) -> str:
    """``message`` without the clauses (after ``"; "``) that offer a library switch
    (:data:`SWITCH`), for a surface that has no such switch (the rig's page).

    >>> without_switches("cut.ulg: truncated; allow_damaged=True reads what could be read")
    'cut.ulg: truncated'
    """
    clauses = message.split("; ")
    return "; ".join(c for i, c in enumerate(clauses) if i == 0 or not re.search(SWITCH, c))
