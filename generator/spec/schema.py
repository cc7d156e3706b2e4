"""JSON Schema (draft 2020-12) of the spec language, generated from the dataclass field table
so the schema, the loader and the defaults cannot drift apart."""
from __future__ import annotations

import dataclasses
import json

from .types import MAX_CHAIN_ENTRIES, FlexibleBody, Inertia, Joint, RigidBody, Spec

_IDENT = {"type": "string", "pattern": "^[A-Za-z_][A-Za-z0-9_]*$"}


def _vector(low, high):
    return {"type": "array", "items": {"type": "number"}, "minItems": low, "maxItems": high}


_VECTORS = {"vec2": (2, 2), "vec3": (3, 3), "vec23": (2, 3)}


def _field_schema(f):
    meta = f.metadata
    kind = meta["kind"]
    if kind == "entity":
        out = _entity_schema(meta["entity"])
    elif kind == "chain":
        out = {"type": "array", "minItems": 1, "maxItems": MAX_CHAIN_ENTRIES, "items": {"oneOf": [
            {"type": "object", "properties": {"joint": _entity_schema(Joint)},
             "required": ["joint"], "additionalProperties": False},
            {"type": "object", "properties": {"body": {"oneOf": [
                _entity_schema(RigidBody), _entity_schema(FlexibleBody)]}},
             "required": ["body"], "additionalProperties": False}]}}
    elif kind in _VECTORS:
        out = _vector(*_VECTORS[kind])
    elif kind == "moment":
        out = {"oneOf": [{"type": "number"}, _vector(3, 3)]}
    elif kind == "inertia":
        out = {"oneOf": [{"type": "number"}, _entity_schema(Inertia)]}
    elif kind == "boolean":
        out = {"type": "boolean"}
    elif kind == "names":
        out = {"type": "array", "items": {"type": "string"}}
    elif kind == "identifier":
        out = dict(_IDENT)
    elif kind == "integer":
        out = {"type": "integer"}
    elif kind == "number":
        out = {"type": "number"}
    else:
        out = {"type": "string"}
    for key, schema_key in (("minimum", "minimum"), ("exclusive_minimum", "exclusiveMinimum"),
                            ("maximum", "maximum"), ("exclusive_maximum", "exclusiveMaximum")):
        if meta.get(key) is not None:
            out[schema_key] = meta[key]
    if meta.get("choices"):
        out["enum"] = list(meta["choices"])
    out["description"] = meta["doc"]
    default = f.default
    if default is not dataclasses.MISSING and default is not None and kind != "entity":
        out["default"] = list(default) if isinstance(default, tuple) else default
    return out


def _entity_schema(cls):
    fields = [f for f in dataclasses.fields(cls) if f.metadata.get("kind") != "internal"]
    required = [f.name for f in fields
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    return {"type": "object", "description": (cls.__doc__ or "").strip(),
            "properties": {f.name: _field_schema(f) for f in fields},
            "required": required, "additionalProperties": False}


def json_schema() -> dict:
    """The JSON Schema of a flexarm spec file."""
    schema = {"$schema": "https://json-schema.org/draft/2020-12/schema",
              "$id": "flexarm-spec.schema.json", "title": "flexarm arm spec"}
    schema.update(_entity_schema(Spec))
    return schema


def json_schema_text() -> str:
    return json.dumps(json_schema(), indent=2, sort_keys=True) + "\n"
