"""The Block editor's side of the station: the flight's library as the page draws it, a Block
composed on the page written as the library's YAML and checked with
:func:`shared.procedure.check_procedure` (the check of ``ground procedure check`` and of the
flight), saved under the run folder's ``procedures/``, and the built-in missions as examples.

A composed Block comes as JSON: ``{"doc", "params": {NAME: {"type", "default"?: TEXT, "range"?:
[TEXT, TEXT], "doc"?}}, "children": {NAME: {"type", "params": {P: TEXT}, "timeout"?}},
"subscriptions": [{"source", "event", "target", "handler", "autonomy"?}]}``; a parameter's text
is read as the manifest (or the Block's own declaration, for a default) types it (a ``str`` stays
text, a number is read as one, lists and dicts as YAML; ``$name`` is a Block parameter), so a
value the check refuses is refused for what it is.
The examples are the Block files of the missions the flight listed, read from the repository's
``flight/task_library/blocks/`` (the ground never imports the flight; it reads the files as text)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import yaml

from ground.procedures import latest_manifest
from shared.atomic import write_atomic
from shared.params import Param
from shared.procedure import NAME, Manifest, ProcedureError, check_procedure, parse_procedure

__all__ = ["EXAMPLES", "EditorError", "check_text", "compose", "example", "library", "procedure_name", "save"]

EXAMPLES = Path(__file__).resolve().parents[2] / "flight" / "task_library" / "blocks"
FOLDER = "procedures"  # under the run folder
MAX_NAME = 64  # the flight's limit of a procedure's name


class EditorError(ValueError):
    """A composed Block, a name or a file the editor refuses; nothing was written or sent."""


def library(console: Any) -> tuple[Manifest, list[str]]:
    """The newest manifest the flight sent and the missions it listed with it."""
    manifest = latest_manifest(console)
    if manifest is None:
        raise EditorError("the flight has sent no library manifest yet: ask for it (`ground procedure manifest`)")
    missions: list[str] = []
    for row in reversed([r for r in console.downlink(kind="Event") if r["body"].get("name") == "library"]):
        data = getattr(console.message(row["id"]), "data", None) or {}
        if data.get("manifest") is not None and isinstance(data.get("missions"), list):
            missions = [str(m) for m in data["missions"]]
            break
    return manifest, missions


def procedure_name(name: Any) -> str:
    if not isinstance(name, str) or not NAME.match(name) or len(name) > MAX_NAME:
        raise EditorError(f"the procedure's name {name!r} must be a word of letters, digits and _ "
                          f"(at most {MAX_NAME}), starting with a letter or _")
    return name


def _value(text: Any, spec: Param | None) -> Any:
    """A field's text as the parameter's declared type reads it (unreadable: the text itself)."""
    if not isinstance(text, str):
        raise EditorError(f"a parameter's value must come as text, got {text!r}")
    if spec is not None and spec.type is str:
        return text
    if spec is not None and spec.type in (int, float):
        try:
            return spec.type(text.strip())
        except ValueError:
            return text
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def _declaration(name: str, raw: Any) -> dict[str, Any]:
    """One Block parameter's declaration from the page: its type, and its default and range read
    as that type (what the check refuses, it refuses naming the parameter)."""
    if not isinstance(raw, dict) or not isinstance(raw.get("type"), str):
        raise EditorError(f"the Block parameter {name!r} must be {{type, default?, range?, doc?}}")
    try:
        kind = Param.type_from_name(raw["type"])
    except ValueError:
        raise EditorError(f"the Block parameter {name!r} has no known type: {raw['type']!r}") from None
    out: dict[str, Any] = {"type": raw["type"]}
    if raw.get("default") not in (None, ""):
        out["default"] = _value(raw["default"], Param(name, kind))
    else:
        out["required"] = True
    bounds = raw.get("range")
    if isinstance(bounds, list) and any(b not in (None, "") for b in bounds):
        out["range"] = [_value(b, Param(name, float)) for b in bounds]
    if raw.get("doc"):
        out["doc"] = str(raw["doc"])
    return out


def compose(block: Any, manifest: Manifest) -> str:
    """The composed Block as the library's YAML (EditorError if it is not shaped as one)."""
    if not isinstance(block, dict):
        raise EditorError("the block must be a JSON object")
    children, subs = block.get("children") or {}, block.get("subscriptions") or []
    declared = block.get("params") or {}
    if not isinstance(children, dict) or not isinstance(subs, list) or not isinstance(declared, dict):
        raise EditorError("the block's params and children must be mappings and its subscriptions a list")
    out: dict[str, Any] = {}
    if block.get("doc"):
        out["doc"] = str(block["doc"])
    out["outcomes"] = ["succeeded", "failed"]
    if declared:
        out["params"] = {str(name): _declaration(str(name), raw) for name, raw in declared.items()}
    elements: dict[str, Any] = {}
    for name, child in children.items():
        if not isinstance(child, dict) or not isinstance(child.get("type"), str) or \
                not isinstance(child.get("params") or {}, dict):
            raise EditorError(f"element {name!r} must be {{type, params}}")
        info = manifest.elements.get(child["type"])
        entry: dict[str, Any] = {"type": child["type"]}
        params = {k: _value(v, info.params.get(k) if info else None) for k, v in (child.get("params") or {}).items()}
        if params:
            entry["params"] = params
        if child.get("timeout") not in (None, ""):
            entry["timeout"] = _value(child["timeout"], Param("timeout", float))
        elements[str(name)] = entry
    out["children"] = elements
    lines = []
    for sub in subs:
        parts = [sub.get(k) for k in ("source", "event", "target", "handler")] if isinstance(sub, dict) else []
        if len(parts) != 4 or not all(isinstance(p, str) for p in parts):
            raise EditorError(f"a subscription must be {{source, event, target, handler}}, got {sub!r}")
        level = sub.get("autonomy")
        lines.append(f"{parts[0]}.{parts[1]} -> {parts[2]}.{parts[3]}" + (f" @{level}" if level else ""))
    out["subscriptions"] = lines
    return yaml.safe_dump(out, sort_keys=False, width=110, allow_unicode=True)


def check_text(text: str, name: str, manifest: Manifest) -> list[dict[str, Any]]:
    """Every problem of the Block: its line, field and message (a malformed part: field '')."""
    try:
        doc = parse_procedure(text, f"{name}.yaml", name)
    except ProcedureError as exc:
        line = exc.where.rsplit(":", 1)[-1]
        return [{"line": int(line) if line.isdigit() else 0, "field": "", "message": exc.message}]
    return [{"line": i.line, "field": i.field, "message": i.message} for i in check_procedure(doc, manifest)]


def save(run_dir: Path, name: str, text: str, *, replace: bool) -> Path:
    """Write the Block to ``RUN/procedures/NAME.yaml``; an existing one only if ``replace``."""
    folder = run_dir / FOLDER
    folder.mkdir(exist_ok=True)
    if not folder.resolve().is_relative_to(run_dir.resolve()):
        raise EditorError(f"{folder} leads out of the run folder: nothing was written")
    path = folder / f"{procedure_name(name)}.yaml"
    try:
        write_atomic(path, text.encode("utf-8"), durable=True, exclusive=not replace, mode=0o644)
    except FileExistsError:
        raise EditorError(f"{path} exists: tick 'replace' to overwrite it") from None
    return path


def example(name: str, missions: list[str]) -> dict[str, Any]:
    """A built-in mission's Block, read-only: its text and its structure for the graph."""
    if name not in missions:
        raise EditorError(f"{name!r} is no mission the flight listed (missions: {', '.join(missions) or 'none'})")
    path = EXAMPLES / f"{procedure_name(name)}.yaml"
    if not path.is_file():
        raise EditorError(f"{name!r} is not a built-in mission with a file here (uplinked ones are kept on board)")
    text = path.read_text(encoding="utf-8")
    try:
        doc = parse_procedure(text, str(path), name)
    except ProcedureError as exc:
        raise EditorError(str(exc)) from None
    children = {c.name: {"type": c.type, "timeout": c.timeout,
                         "params": c.params if isinstance(c.params, str) else
                         {k: json.loads(json.dumps(v, default=str)) for k, v in c.params.items()}}
                for c in doc.children.values()}
    subs = [{"source": s.source, "event": s.event, "target": s.target, "handler": s.handler,
             "autonomy": s.autonomy.label if s.autonomy.value else None} for s in doc.subscriptions]
    return {"name": name, "file": str(path.relative_to(EXAMPLES.parents[2])), "text": text, "doc": doc.doc,
            "outcomes": list(doc.outcomes), "inputs": list(doc.inputs), "children": children, "subscriptions": subs,
            "params": {p.name: p.to_dict() for p in doc.params}}
