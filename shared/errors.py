"""The one error of a file a person wrote (link profile, scenario, object dictionary): it names
the file, the field and the problem, so the person can fix it without reading code."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

__all__ = ["FileFieldError", "read_yaml"]


class FileFieldError(ValueError):
    """``source: where: problem``; nothing of the file has been applied."""

    def __init__(self, source: str, where: str, problem: str) -> None:
        super().__init__(f"{source}: {where}: {problem}")
        self.source = source
        self.where = where
        self.problem = problem


def read_yaml(path: str | Path, error: type[FileFieldError], what: str = "YAML") -> Any:
    """The parsed file, or ``error`` naming it: unreadable, or not valid ``what``."""
    source = str(path)
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise error(source, "file", f"cannot read: {exc.strerror or exc}") from exc
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise error(source, "file", f"not valid {what}: {exc}") from exc
