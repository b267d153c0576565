"""The API definition as OpenAPI 3.0, the version OGC API – Processes' ``oas30`` class names.

FastAPI writes OpenAPI 3.1, whose schemas are JSON Schema 2020-12; 3.0 has its own schema
dialect. :func:`as_openapi_30` rewrites the 3.1 constructs pydantic produces into their 3.0
equivalents: a ``null`` branch of ``anyOf``/``oneOf`` or of a type list becomes ``nullable``,
``const`` a one-value ``enum``, numeric ``exclusiveMinimum``/``exclusiveMaximum`` the boolean
form, a list of ``examples`` one ``example``, ``contentEncoding``/``contentMediaType`` of a
string ``format: binary``, and a tuple's ``prefixItems`` one ``items`` schema. A ``$ref`` with
other members is wrapped in ``allOf`` (3.0 ignores a reference's siblings), and the ``$defs`` of
a JSON schema embedded in a response move to ``components/schemas``, where its references point.
"""

from __future__ import annotations

import copy
from typing import Any

OPENAPI_VERSION = "3.0.3"


def _is_null(schema: Any) -> bool:
    return isinstance(schema, dict) and schema.get("type") == "null" and len(schema) == 1


def _schema_30(node: dict[str, Any]) -> dict[str, Any]:
    """One (already recursively converted) schema object in the 3.0 dialect."""
    out = dict(node)
    for key in ("anyOf", "oneOf"):
        options = out.get(key)
        if isinstance(options, list) and any(_is_null(o) for o in options):
            rest = [o for o in options if not _is_null(o)]
            del out[key]
            out["nullable"] = True
            if len(rest) == 1 and "$ref" not in rest[0]:
                out = {**rest[0], **out}
            elif len(rest) == 1:
                out["allOf"] = rest
            elif rest:
                out[key] = rest
    kinds = out.get("type")
    if isinstance(kinds, list):
        named = [k for k in kinds if k != "null"]
        if len(named) < len(kinds):
            out["nullable"] = True
        if len(named) == 1:
            out["type"] = named[0]
        else:
            del out["type"]
            if named:
                out["anyOf"] = [{"type": k} for k in named]
    elif kinds == "null":
        del out["type"]
        out["nullable"] = True
    if "const" in out:
        out["enum"] = [out.pop("const")]
    for bound, plain in (("exclusiveMinimum", "minimum"), ("exclusiveMaximum", "maximum")):
        value = out.get(bound)
        if isinstance(value, int | float) and not isinstance(value, bool):
            out[plain] = value
            out[bound] = True
    if isinstance(out.get("examples"), list):
        examples = out.pop("examples")
        if examples:
            out["example"] = examples[0]
    if "contentEncoding" in out or "contentMediaType" in out:
        encoding = out.pop("contentEncoding", None)
        out.pop("contentMediaType", None)
        if out.get("type") == "string" and encoding in (None, "binary"):
            out.setdefault("format", "binary")
    if isinstance(out.get("prefixItems"), list):
        # a tuple: 3.0 has no per-position items, so any item may take any of the positions' schemas
        positions = out.pop("prefixItems")
        distinct = [schema for i, schema in enumerate(positions) if schema not in positions[:i]]
        out["items"] = distinct[0] if len(distinct) == 1 else {"anyOf": distinct}
    if "$ref" in out and len(out) > 1:
        ref = out.pop("$ref")
        out["allOf"] = [{"$ref": ref}]
    return out


def _convert(node: Any, *, in_schema: bool) -> Any:
    if isinstance(node, list):
        return [_convert(v, in_schema=in_schema) for v in node]
    if not isinstance(node, dict):
        return node
    out: dict[str, Any] = {}
    for key, value in node.items():
        if in_schema and key == "properties" and isinstance(value, dict):
            out[key] = {name: _convert(v, in_schema=True) for name, v in value.items()}
        elif in_schema and key in ("example", "examples", "default", "enum", "const"):
            out[key] = value  # values, not schemas
        else:
            child_in_schema = in_schema or key in ("schema", "schemas")
            if key == "schemas" and isinstance(value, dict):
                out[key] = {name: _convert(v, in_schema=True) for name, v in value.items()}
            else:
                out[key] = _convert(value, in_schema=child_in_schema)
    return _schema_30(out) if in_schema else out


def _hoist_defs(node: Any, found: dict[str, Any]) -> Any:
    """`node` without the ``$defs`` of embedded JSON schemas, which go into `found`.

    Their ``#/$defs/NAME`` references point at ``#/components/schemas/NAME`` instead.
    """
    if isinstance(node, list):
        return [_hoist_defs(v, found) for v in node]
    if not isinstance(node, dict):
        return node
    out = {}
    for key, value in node.items():
        if key == "$defs" and isinstance(value, dict):
            for name, schema in value.items():
                found[name] = _hoist_defs(schema, found)
        elif key == "$ref" and isinstance(value, str) and value.startswith("#/$defs/"):
            out[key] = "#/components/schemas/" + value.removeprefix("#/$defs/")
        else:
            out[key] = _hoist_defs(value, found)
    return out


def as_openapi_30(doc: dict[str, Any]) -> dict[str, Any]:
    """A copy of an OpenAPI 3.1 document (as FastAPI makes it) as OpenAPI 3.0.3."""
    found: dict[str, Any] = {}
    hoisted: dict[str, Any] = _hoist_defs(copy.deepcopy(doc), found)
    schemas = hoisted.setdefault("components", {}).setdefault("schemas", {})
    for name, schema in found.items():
        schemas.setdefault(name, schema)
    converted: dict[str, Any] = _convert(hoisted, in_schema=False)
    converted["openapi"] = OPENAPI_VERSION
    return converted
