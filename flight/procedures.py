"""The missions the flight can run: its built-in Block files and the procedures the ground
uplinked.

A procedure comes up as one signed command (``procedure``: its name and its YAML, deflated to
fit a command). It is checked on board twice, as the ground checked it against the library
manifest (:func:`shared.procedure.check_procedure`) and by building it against the library
itself; anything wrong refuses it whole, nothing kept. A procedure that passed is kept in the
flight's store (it survives a restart) and runs by its own name, like a built-in mission.
"""

from __future__ import annotations

import logging
import zlib
from pathlib import Path

from flight.taskforce import REGISTRY, BlockSpec, build
from flight.taskforce.block import DefinitionError
from flight.taskforce.loader import load_spec, spec_of
from flight.taskforce.manifest import library_manifest
from flight.taskforce.registry import Registry
from shared.procedure import MAX_PROCEDURE_BYTES, NAME, Manifest, ProcedureError, check_procedure, parse_procedure
from shared.store import Store

__all__ = ["MAX_PROCEDURES", "ProcedureLibrary", "ProcedureRefused"]

log = logging.getLogger("flight.procedures")
STORE_KEY = "procedures"  # name -> YAML text of every procedure kept
MAX_PROCEDURES = 32  # kept at once; uplink a new version under the same name to replace one
MAX_ERRORS = 8  # named in one refusal (a command's answer is short)


class ProcedureRefused(Exception):
    """An uplinked procedure refused whole: every problem found, each ``file:line: ...``."""

    def __init__(self, problems: list[str]) -> None:
        super().__init__("; ".join(problems[:MAX_ERRORS]) + (f" (+{len(problems) - MAX_ERRORS} more)"
                                                              if len(problems) > MAX_ERRORS else ""))
        self.problems = problems


class ProcedureLibrary:
    """Built-in missions and uplinked procedures, by name; uplinked ones in their own registry
    (over the flight's), so a procedure can use the whole library but never replace part of it."""

    def __init__(self, store: Store, builtin: dict[str, Path], registry: Registry = REGISTRY) -> None:
        self._store = store
        self._builtin = dict(builtin)
        self.registry = Registry(parent=registry)
        self._texts: dict[str, str] = {}
        for name, text in dict(store.get(STORE_KEY) or {}).items():
            try:
                self._admit(str(name), str(text))
            except ProcedureRefused as exc:  # kept by an older flight whose library differed
                log.error("procedure %s kept in the store no longer loads: %s", name, exc)

    def manifest(self) -> Manifest:
        return library_manifest(self.registry)

    def names(self) -> list[str]:
        """Every mission a command can start: built-in, then uplinked."""
        return [*self._builtin, *sorted(self._texts)]

    def uplinked(self) -> list[str]:
        return sorted(self._texts)

    def spec(self, name: str) -> BlockSpec:
        """The Block of mission ``name`` (KeyError if there is none)."""
        if name in self._builtin:
            return load_spec(self._builtin[name], REGISTRY)
        if name in self._texts:
            entry = self.registry.lookup(name)
            assert isinstance(entry, BlockSpec)
            return entry
        raise KeyError(f"no mission {name!r} (missions: {', '.join(self.names())})")

    def upload(self, name: str, packed: bytes, taken: set[str]) -> BlockSpec:
        """Check and keep procedure ``name`` (``packed``: its YAML, deflated); ``taken`` are the
        names it may not have (other commands). :class:`ProcedureRefused` with every problem."""
        if not NAME.match(name) or len(name) > 64:
            raise ProcedureRefused([f"procedure name {name!r} must be a word of letters, digits and _ (at most 64)"])
        if name in taken or name in self._builtin or (name not in self._texts and name in self.registry.names()):
            raise ProcedureRefused([f"{name!r} is already a command or part of the flight's library: choose another name"])
        if name not in self._texts and len(self._texts) >= MAX_PROCEDURES:
            raise ProcedureRefused([f"{MAX_PROCEDURES} procedures are kept already"])
        text = _inflate(packed)
        spec = self._admit(name, text)
        with self._store.transaction():
            self._store.put(STORE_KEY, dict(self._texts))
        return spec

    def _admit(self, name: str, text: str) -> BlockSpec:
        file = f"{name}.yaml"
        try:
            doc = parse_procedure(text, file, name)
        except ProcedureError as exc:
            raise ProcedureRefused([str(exc)]) from None
        issues = check_procedure(doc, self.manifest())
        if issues:
            raise ProcedureRefused([i.render(file) for i in issues])
        spec = spec_of(doc, file)
        previous = self.registry.blocks.pop(name, None)
        try:
            build(spec, name, self.registry)
        except DefinitionError as exc:
            if previous is not None:
                self.registry.blocks[name] = previous
            raise ProcedureRefused([str(exc)]) from None
        self.registry.blocks[name] = spec
        self._texts[name] = text
        return spec


def _inflate(packed: bytes) -> str:
    if not isinstance(packed, bytes):
        raise ProcedureRefused(["the procedure must come as bytes (its YAML, deflated)"])
    try:
        inflater = zlib.decompressobj()
        raw = inflater.decompress(packed, MAX_PROCEDURE_BYTES + 1)
    except zlib.error as exc:
        raise ProcedureRefused([f"the procedure does not inflate: {exc}"]) from None
    if len(raw) > MAX_PROCEDURE_BYTES or inflater.unconsumed_tail:
        raise ProcedureRefused([f"the procedure inflates beyond {MAX_PROCEDURE_BYTES // 1024} KB"])
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ProcedureRefused([f"the procedure is not UTF-8 text: {exc}"]) from None
