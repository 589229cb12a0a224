"""The JSON files the framework writes and reads back: strict JSON, written whole or not at all.

Every result file (``metrics.json``, a study's ``sweep.json``, ``robustness.json``, ...) is written through
:func:`write_json`: a number that is not finite (a run that diverged has no RMS) is written as ``null``, never
as the bare ``NaN`` / ``Infinity`` that Python's ``json`` module would emit and other readers refuse; and the
file is written beside its place and renamed onto it, so that a command stopped while writing leaves the old
file or the new one, never half of one. :func:`read_json` reads such a file back (a study's resume files) and
names the file when it is damaged.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

from .exceptions import InputError


def finite_or_none(value: Any) -> Any:
    """``value`` with every float that is not finite replaced by None, through dicts, lists and tuples."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {key: finite_or_none(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_or_none(item) for item in value]
    return value


def dumps(data: Any) -> str:
    """Strict JSON text of ``data`` (non-finite numbers as null), indented, with a final newline."""
    return json.dumps(finite_or_none(data), indent=2, allow_nan=False) + "\n"


def write_json(path: Path, data: Any) -> None:
    """Write ``data`` to ``path`` as strict JSON, atomically (a temporary file beside it, then a rename)."""
    temporary = path.with_name(f".{path.name}.part")
    temporary.write_text(dumps(data))
    os.replace(temporary, path)


def read_json(path: Path, what: str) -> Any:
    """The JSON document in ``path`` (``what`` it is, for the error), or an InputError naming the file."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{path}: no such file ({what})") from None
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(f"{path}: cannot read the {what}: {err}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        raise InputError(f"{path}: the {what} is damaged ({'empty' if not text.strip() else err}); "
                         "start again with a new --out") from None
