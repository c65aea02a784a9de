"""JSON Schema of the case *file* format (actions as one-key mappings), for editor validation."""

from __future__ import annotations

import copy
from typing import Any

from casecoord.cases.model import ACTION_MODELS, BARE_ACTIONS, CaseFile


def _tidy(node: Any) -> None:
    """Drop the internal ``kind`` discriminators; role-keyed mappings admit no other keys (as the loader)."""
    if isinstance(node, dict):
        node.pop("discriminator", None)
        if "patternProperties" in node:
            node.setdefault("additionalProperties", False)
        for value in node.values():
            _tidy(value)
    elif isinstance(node, list):
        for value in node:
            _tidy(value)


def file_schema() -> dict[str, Any]:
    """The schema of a case file: one case, or a list of cases."""
    schema = copy.deepcopy(CaseFile.json_schema())
    defs = schema["$defs"]
    for name, model in ACTION_MODELS.items():
        title = model.__name__
        internal = defs[title]
        props = {k: v for k, v in internal.get("properties", {}).items() if k != "kind"}
        required = [r for r in internal.get("required", []) if r != "kind"]
        params: dict[str, Any] = {"type": "object", "properties": props, "additionalProperties": False}
        if required:
            params["required"] = required
        if name == "wait":
            params["oneOf"] = [{"required": ["seconds"]}, {"required": ["until"]}]
        if name in BARE_ACTIONS:  # every parameter has a default: 'kick:' (null) and the bare word 'kick' too
            params = {"anyOf": [{"type": "null"}, params]}
        as_mapping = {
            "type": "object",
            "properties": {name: params},
            "required": [name],
            "additionalProperties": False,
        }
        entry: dict[str, Any] = {"title": title, "description": (model.__doc__ or "").strip()}
        entry["anyOf"] = [as_mapping, {"const": name}] if name in BARE_ACTIONS else [as_mapping]
        defs[title] = entry
    _tidy(schema)
    # a list of cases or one case; as if/then/else rather than anyOf, so that an editor names the wrong field
    # of a case instead of "not valid under any of the given schemas"
    if schema.pop("anyOf", None) is not None:
        case = {"$ref": "#/$defs/Case"}
        schema.update({"if": {"type": "array"}, "then": {"items": case}, "else": case})
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "casecoord case file"
    schema["description"] = "One case or a list of cases (see docs/case-format.md)."
    return schema
