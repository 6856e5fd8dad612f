"""The library: Tasks and Blocks discoverable by name (the seed's drag-and-drop library).

Tasks register with ``@register_task("name")``; Blocks are YAML files in registered folders
(``flight/taskforce/library/`` is one; issue 7 adds its own) or :class:`BlockSpec` objects
registered from Python. A :class:`Registry` may have a parent, so a test or a mission can add
its own elements without touching the global library.
"""

from __future__ import annotations

import importlib
import pkgutil
from pathlib import Path
from typing import Callable, TypeVar, Union

from flight.taskforce.block import BlockSpec, DefinitionError
from flight.taskforce.task import Task

__all__ = ["Registry", "REGISTRY", "register_task", "register_block", "discover"]

T = TypeVar("T", bound=type[Task])
Entry = Union[type[Task], BlockSpec]


class Registry:
    def __init__(self, parent: Registry | None = None) -> None:
        self.parent = parent
        self.tasks: dict[str, type[Task]] = {}
        self.blocks: dict[str, BlockSpec] = {}
        self.block_files: dict[str, Path] = {}
        self._loading: set[str] = set()

    # ---- registering
    def register_task(self, name: str) -> Callable[[T], T]:
        """Decorator: make a Task class available under ``name``."""

        def deco(cls: T) -> T:
            if not (isinstance(cls, type) and issubclass(cls, Task)):
                raise TypeError(f"@register_task({name!r}) needs a Task subclass, got {cls!r}")
            old = self.tasks.get(name)
            if old is not None and (old.__module__, old.__qualname__) != (cls.__module__, cls.__qualname__):
                raise ValueError(f"task type {name!r} is already registered ({old.__module__}.{old.__qualname__})")
            self.tasks[name] = cls
            return cls

        return deco

    def register_block(self, spec: BlockSpec) -> BlockSpec:
        if spec.name in self.tasks:
            raise ValueError(f"{spec.name!r} is already a task type")
        self.blocks[spec.name] = spec
        return spec

    def add_folder(self, folder: str | Path) -> list[str]:
        """Register every ``*.yaml`` under ``folder`` as a Block named by its file stem (loaded on first use)."""
        names = []
        for path in sorted(Path(folder).rglob("*.yaml")):
            prev = self.block_files.get(path.stem)
            if prev is not None and prev.resolve() != path.resolve():
                raise ValueError(f"block {path.stem!r} is defined twice: {prev} and {path}")
            self.block_files[path.stem] = path
            names.append(path.stem)
        return names

    # ---- looking up
    def lookup(self, name: str) -> Entry:
        """The Task class or BlockSpec called ``name``; KeyError with the known names if none."""
        found = self._find(name)
        if found is None:
            raise KeyError(f"unknown task type {name!r} (known: {', '.join(self.names())})")
        return found

    def _find(self, name: str) -> Entry | None:
        if name in self.tasks:
            return self.tasks[name]
        if name in self.blocks:
            return self.blocks[name]
        if name in self.block_files:
            if name in self._loading:
                raise DefinitionError(f"block {name!r} includes itself", str(self.block_files[name]))
            from flight.taskforce.loader import load_spec

            self._loading.add(name)
            try:
                spec = load_spec(self.block_files[name], registry=self)
            finally:
                self._loading.discard(name)
            self.blocks[name] = spec
            return spec
        return self.parent._find(name) if self.parent is not None else None

    def names(self) -> list[str]:
        own = set(self.tasks) | set(self.blocks) | set(self.block_files)
        return sorted(own | (set(self.parent.names()) if self.parent else set()))

    def name_of(self, cls: type[Task]) -> str:
        for reg in self._chain():
            for n, c in reg.tasks.items():
                if c is cls:
                    return n
        return cls.__name__

    def _chain(self):  # noqa: ANN202
        r: Registry | None = self
        while r is not None:
            yield r
            r = r.parent

    def describe(self) -> list[dict[str, object]]:
        """The library as the ground would list it: name, kind, doc, parameters, events."""
        out: list[dict[str, object]] = []
        for n in self.names():
            e = self.lookup(n)
            if isinstance(e, BlockSpec):
                out.append({"name": n, "kind": "block", "doc": e.doc, "outcomes": list(e.outcomes),
                            "params": [p.name for p in e.params]})
            else:
                out.append({"name": n, "kind": "task", "doc": (e.doc or (e.__doc__ or "")).strip().split("\n")[0],
                            "outcomes": list(e.outcomes), "events": list(e.events),
                            "handlers": list(e._handlers), "repeat_safe": e.repeat_safe,
                            "params": [{"name": p.name, "type": p.type.__name__, "default": p.default,
                                        "range": p.range} for p in e.params]})
        return out


REGISTRY = Registry()


def register_task(name: str, registry: Registry | None = None) -> Callable[[T], T]:
    """``@register_task("plan_arm")`` on a Task subclass puts it in the (global) library."""
    return (registry or REGISTRY).register_task(name)


def register_block(spec: BlockSpec, registry: Registry | None = None) -> BlockSpec:
    return (registry or REGISTRY).register_block(spec)


def discover(package: str) -> list[str]:
    """Import every module of ``package`` (e.g. ``flight.task_library``) so their Tasks register."""
    pkg = importlib.import_module(package)
    mods = [package]
    for m in pkgutil.walk_packages(pkg.__path__, prefix=f"{package}."):
        importlib.import_module(m.name)
        mods.append(m.name)
    return mods
