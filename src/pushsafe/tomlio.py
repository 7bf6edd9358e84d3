"""Reading the project's TOML files: a shipped preset by name, or a path."""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from .errors import PushsafeError


def read_toml(
    spec: str | Path, presets: dict[str, str], what: str, error: type[PushsafeError]
) -> tuple[dict, str]:
    """Parse a preset (``presets`` maps names to files in ``pushsafe.presets``) or a file.

    Returns the parsed data and its source (the preset name or the path).

    Raises
    ------
    error
        One line naming the file: missing, unreadable or not TOML.
    """
    name = str(spec)
    if name in presets:
        text = resources.files("pushsafe.presets").joinpath(presets[name]).read_text()
        source = name
    else:
        path = Path(name)
        if not path.is_file():
            known = ", ".join(presets)
            raise error(f"{what} {name!r} is neither a preset ({known}) nor a file")
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise error(f"{what} file {name}: cannot be read ({exc})") from None
        source = str(path)
    try:
        return tomllib.loads(text), source
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{what} file {source}: not valid TOML ({exc})") from None
