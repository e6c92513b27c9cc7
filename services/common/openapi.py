"""JSON Schemas of protobuf messages under protobuf's JSON mapping, for the OpenAPI documents.

The HTTP bodies are the .proto messages, so their schemas are generated from the descriptors
rather than written twice: lowerCamelCase names, 64-bit integers as strings, bytes as
base64, enums by name, maps as objects, well-known wrappers not used.
"""

from __future__ import annotations

from google.protobuf.descriptor import Descriptor, EnumDescriptor, FieldDescriptor

_SCALARS = {
    FieldDescriptor.TYPE_DOUBLE: {"type": "number"},
    FieldDescriptor.TYPE_FLOAT: {"type": "number"},
    FieldDescriptor.TYPE_INT32: {"type": "integer", "format": "int32"},
    FieldDescriptor.TYPE_SINT32: {"type": "integer", "format": "int32"},
    FieldDescriptor.TYPE_SFIXED32: {"type": "integer", "format": "int32"},
    FieldDescriptor.TYPE_UINT32: {
        "type": "integer",
        "format": "int64",
        "minimum": 0,
        "maximum": 4294967295,
    },
    FieldDescriptor.TYPE_FIXED32: {
        "type": "integer",
        "format": "int64",
        "minimum": 0,
        "maximum": 4294967295,
    },
    FieldDescriptor.TYPE_INT64: {"type": "string", "format": "int64", "pattern": "^-?[0-9]+$"},
    FieldDescriptor.TYPE_SINT64: {"type": "string", "format": "int64", "pattern": "^-?[0-9]+$"},
    FieldDescriptor.TYPE_SFIXED64: {"type": "string", "format": "int64", "pattern": "^-?[0-9]+$"},
    FieldDescriptor.TYPE_UINT64: {"type": "string", "format": "uint64", "pattern": "^[0-9]+$"},
    FieldDescriptor.TYPE_FIXED64: {"type": "string", "format": "uint64", "pattern": "^[0-9]+$"},
    FieldDescriptor.TYPE_BOOL: {"type": "boolean"},
    FieldDescriptor.TYPE_STRING: {"type": "string"},
    FieldDescriptor.TYPE_BYTES: {"type": "string", "format": "byte"},
}


def _ref(name: str) -> dict:
    return {"$ref": f"#/components/schemas/{name}"}


def message_schemas(roots: list[Descriptor]) -> dict[str, dict]:
    """Component schemas for the root messages and everything they reference."""
    out: dict[str, dict] = {}
    todo: list[Descriptor | EnumDescriptor] = list(roots)
    while todo:
        d = todo.pop()
        if d.full_name in out:
            continue
        if isinstance(d, EnumDescriptor):
            out[d.full_name] = {"type": "string", "enum": [v.name for v in d.values]}
            continue
        props: dict[str, dict] = {}
        for f in d.fields:
            props[f.json_name] = _field_schema(f, todo)
        out[d.full_name] = {"type": "object", "properties": props, "additionalProperties": False}
    return out


def _field_schema(f: FieldDescriptor, todo: list) -> dict:
    if f.message_type is not None and f.message_type.GetOptions().map_entry:
        value = f.message_type.fields_by_name["value"]
        return {"type": "object", "additionalProperties": _single(value, todo)}
    single = _single(f, todo)
    if f.is_repeated:
        return {"type": "array", "items": single}
    return single


def _single(f: FieldDescriptor, todo: list) -> dict:
    if f.type == FieldDescriptor.TYPE_MESSAGE:
        todo.append(f.message_type)
        return _ref(f.message_type.full_name)
    if f.type == FieldDescriptor.TYPE_ENUM:
        todo.append(f.enum_type)
        return _ref(f.enum_type.full_name)
    return dict(_SCALARS[f.type])
