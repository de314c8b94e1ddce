"""The one YAML loader of vinenav: a syntax error is one line with the file, line and column."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from vinenav.errors import InputError


def load_yaml(path: Path, what: str = "file") -> Any:
    """The YAML document of ``path`` (PyYAML's ``safe_load``: YAML 1.1 types).

    Args:
        path: the file.
        what: what the file is, for messages ("scenario", "experiment file"…).

    Raises:
        InputError: the file cannot be read (not found, not UTF-8) or is not valid YAML; the
            message names the line (``path:LINE``) and column of the problem when PyYAML knows it.
    """
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"no such {what}", path=path) from None
    except OSError as exc:
        raise InputError(f"cannot read the {what}: {exc.strerror or exc}", path=path) from None
    except UnicodeDecodeError as exc:
        raise InputError(f"the {what} is not UTF-8 text ({exc.reason})", path=path) from None
    try:
        return yaml.safe_load(text)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        problem = " ".join(str(p) for p in (exc.context, exc.problem) if p)
        if mark is None:
            raise InputError(f"not valid YAML: {problem}", path=path) from None
        raise InputError(
            f"column {mark.column + 1}: not valid YAML: {problem}", path=path, line=mark.line + 1
        ) from None
    except yaml.YAMLError as exc:
        raise InputError(f"not valid YAML: {str(exc).splitlines()[0]}", path=path) from None


def resolve_relative(base: Path, path: Path | None) -> Path | None:
    """``path`` as written in a settings file in folder ``base``: an absolute path as it is, a
    relative one against ``base`` (resolved); ``None`` stays ``None``."""
    return None if path is None else (path if path.is_absolute() else (base / path).resolve())
