"""Procedures from the ground: the flight's library manifest as it came down, a procedure file
checked against it, packed for the uplink, and a crew procedure translated into a Block.

The check is :func:`shared.procedure.check_procedure`, the one the flight runs again on board;
the manifest is the last one the flight sent (``ground procedure manifest`` asks for it).
A crew procedure is a numbered list of steps, each an action on an object with its check, as
astronauts' procedures are written (YAML)::

    title: Remove the CTB from bay lower-left
    steps:
      - {step: 1, action: go to, object: rack, slot: lower-left}
      - {step: 2, action: locate, objects: [restraint, ctb]}
      - {step: 3, action: release, object: restraint, check: the strap swings free}

``ops/crew_actions.yaml`` says which library element does each action (and which of the
step's fields fill its parameters); a step whose action is not there is named, not guessed.
"""

from __future__ import annotations

import re
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from ground.console import ConsoleError
from shared.errors import FileFieldError
from shared.procedure import NAME, Manifest, ManifestError, ProcedureError, check_procedure, parse_procedure
from shared.protocol import MAX_COMMAND_BYTES

__all__ = ["CREW_ACTIONS", "ImportResult", "ProcedureFileError", "check_file", "import_crew", "latest_manifest",
           "pack"]

CREW_ACTIONS = Path(__file__).resolve().parents[1] / "ops" / "crew_actions.yaml"
PACK_LIMIT = MAX_COMMAND_BYTES - 512  # what a deflated procedure may take of one command (the rest: its envelope)
_FIELD = re.compile(r"\{(\w+)\}")


class ProcedureFileError(FileFieldError):
    """A procedure or crew-procedure file, or the action table, that cannot be used."""


def latest_manifest(console: Any) -> Manifest | None:
    """The newest library manifest the flight sent down (None if it never did)."""
    rows = [r for r in console.downlink(kind="Event") if r["body"].get("name") == "library"]
    for row in reversed(rows):
        try:
            data = getattr(console.message(row["id"]), "data", None)
            return Manifest.decode(data.get("manifest") if isinstance(data, dict) else None)
        except (ConsoleError, ManifestError):
            continue  # a damaged one: an older one may do
    return None


def check_file(path: Path, manifest: Manifest, name: str | None = None) -> tuple[str, list[str]]:
    """The procedure's text and every problem of it, each ``file:line: field: what``."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        return "", [f"{path}: cannot read: {exc}"]
    block = name or path.stem
    if not NAME.match(block):
        return text, [f"{path}: the procedure's name {block!r} must be a word of letters, digits and _"]
    try:
        doc = parse_procedure(text, str(path), block)
    except ProcedureError as exc:
        return text, [str(exc)]
    return text, [i.render(str(path)) for i in check_procedure(doc, manifest)]


def pack(text: str) -> bytes:
    """The procedure deflated for one command; ValueError if it will not fit."""
    packed = zlib.compress(text.encode("utf-8"), 9)
    if len(packed) > PACK_LIMIT:
        raise ValueError(f"the procedure is {len(packed)} bytes deflated, more than the {PACK_LIMIT} one command "
                         "carries: move part of it into a Block of its own")
    return packed


@dataclass
class ImportResult:
    text: str  # the Block, as YAML
    unmapped: list[str]  # the steps no library element does, each saying why


def _load_actions(path: Path) -> dict[str, dict[str, Any]]:
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise ProcedureFileError(str(path), "actions", f"cannot be read: {exc}") from None
    actions = doc.get("actions") if isinstance(doc, dict) else None
    if not isinstance(actions, dict):
        raise ProcedureFileError(str(path), "actions", "must map action names to {type, params, fields}")
    for action, entry in actions.items():
        if not isinstance(entry, dict) or not isinstance(entry.get("type"), str) or \
                not isinstance(entry.get("params", {}), dict) or not isinstance(entry.get("fields", []), list):
            raise ProcedureFileError(str(path), f"actions.{action}", "must be {type: NAME, params: {...}, fields: [...]}")
    return actions


def _fill(value: Any, step: dict[str, Any]) -> Any:
    """``"{field}"`` anywhere in a value becomes the step's field (whole strings keep its type)."""
    if isinstance(value, str):
        whole = _FIELD.fullmatch(value)
        if whole:
            return step[whole.group(1)]
        return _FIELD.sub(lambda m: str(step[m.group(1)]), value)
    if isinstance(value, dict):
        return {k: _fill(v, step) for k, v in value.items()}
    if isinstance(value, list):
        return [_fill(v, step) for v in value]
    return value


def import_crew(path: Path, manifest: Manifest, actions_file: Path = CREW_ACTIONS) -> ImportResult:
    """The crew procedure at ``path`` as a Block: each step one element, in order, each step's
    success starting the next and any failure failing the whole; what cannot be mapped is named."""
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ProcedureFileError(str(path), "steps", f"cannot be read: {exc}") from None
    steps = doc.get("steps") if isinstance(doc, dict) else None
    if not isinstance(steps, list) or not steps:
        raise ProcedureFileError(str(path), "steps", "must be a numbered list of {step, action, object, ...}")
    actions = _load_actions(actions_file)
    children: dict[str, Any] = {}
    ends: list[tuple[str, str]] = []  # (element, its success event)
    unmapped: list[str] = []
    for i, step in enumerate(steps):
        where = f"steps[{i}]"
        if not isinstance(step, dict) or not isinstance(step.get("action"), str):
            unmapped.append(f"{path}: {where}: a step needs an action")
            continue
        number = step.get("step", i + 1)
        action = step["action"].strip().lower()
        entry = actions.get(action)
        if entry is None:
            unmapped.append(f"{path}: {where} (step {number}): no robotic task does {step['action']!r} "
                            f"(known actions: {', '.join(sorted(actions))})")
            continue
        missing = [f for f in entry.get("fields", []) if f not in step]
        if missing:
            unmapped.append(f"{path}: {where} (step {number}): {step['action']!r} needs {', '.join(missing)}")
            continue
        info = manifest.elements.get(entry["type"])
        if info is None:
            unmapped.append(f"{path}: {where} (step {number}): the flight's library has no {entry['type']!r}")
            continue
        name = f"s{number}_" + re.sub(r"\W+", "_", action).strip("_")
        children[name] = {"type": entry["type"], "params": _fill(entry.get("params", {}), step)}
        ends.append((name, "succeeded" if "succeeded" in info.emits else "done"))
    subs = []
    if ends:
        subs.append(f"self.start -> {ends[0][0]}.start")
        subs += [f"{a}.{ok} -> {b}.start" for (a, ok), (b, _) in zip(ends, ends[1:])]
        subs.append(f"{ends[-1][0]}.{ends[-1][1]} -> self.succeeded")
        subs += [f"{name}.failed -> self.failed" for name, _ in ends]
    block = {"doc": str(doc.get("title", path.stem)), "outcomes": ["succeeded", "failed"], "children": children,
             "subscriptions": subs}
    return ImportResult(yaml.safe_dump(block, sort_keys=False, width=110), unmapped)
