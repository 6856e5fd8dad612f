"""The errors of a value that breaks its rule: :class:`FieldError` names the field,
:class:`FileFieldError` also the file a person wrote (link profile, scenario, object
dictionary), so the person can fix it without reading code."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import yaml

__all__ = ["FieldError", "FileFieldError", "in_file", "read_yaml"]


class FieldError(ValueError):
    """``where: problem``: the field's path (``faults[0].params.mu``, ``--latency``) and what is wrong."""

    def __init__(self, where: str, problem: str) -> None:
        super().__init__(where, problem)
        self.where = where
        self.problem = problem

    def __str__(self) -> str:
        return f"{self.where}: {self.problem}"


class FileFieldError(FieldError):
    """``source: where: problem``; nothing of the file has been applied."""

    def __init__(self, source: str, where: str, problem: str) -> None:
        ValueError.__init__(self, source, where, problem)
        self.source = source
        self.where = where
        self.problem = problem

    def __str__(self) -> str:
        return f"{self.source}: {self.where}: {self.problem}"


@contextmanager
def in_file(source: str, error: type[FileFieldError]) -> Iterator[None]:
    """Inside, a :class:`FieldError` leaves as ``error`` naming ``source`` (one that names a
    file already, another file's, leaves as it is)."""
    try:
        yield
    except FileFieldError:
        raise
    except FieldError as exc:
        raise error(source, exc.where, exc.problem) from None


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
