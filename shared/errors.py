"""The one error of a file a person wrote (link profile, scenario, object dictionary): it names
the file, the field and the problem, so the person can fix it without reading code."""

from __future__ import annotations

__all__ = ["FileFieldError"]


class FileFieldError(ValueError):
    """``source: where: problem``; nothing of the file has been applied."""

    def __init__(self, source: str, where: str, problem: str) -> None:
        super().__init__(f"{source}: {where}: {problem}")
        self.source = source
        self.where = where
        self.problem = problem
