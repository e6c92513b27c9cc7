"""google.rpc.Status and BadRequest, decoded with protobuf alone.

The services attach a google.rpc.Status to every error (trailer ``grpc-status-details-bin``);
the SDK reads the field a BadRequest names from it. The two messages are declared here in a
private descriptor pool instead of depending on googleapis-common-protos and grpcio-status,
so the SDK needs protobuf and grpcio only, and a process that also loads the real
``google.rpc`` modules (the services) sees no clash in the default pool.
"""

from __future__ import annotations

from google.protobuf import any_pb2, descriptor_pb2, descriptor_pool, message_factory

DETAILS_KEY = "grpc-status-details-bin"
_F = descriptor_pb2.FieldDescriptorProto


def _build_pool() -> descriptor_pool.DescriptorPool:
    pool = descriptor_pool.DescriptorPool()
    any_file = descriptor_pb2.FileDescriptorProto()
    any_pb2.DESCRIPTOR.CopyToProto(any_file)
    pool.Add(any_file)
    fd = descriptor_pb2.FileDescriptorProto(
        name="graspd/schema/rpc_status.proto",
        package="google.rpc",
        dependency=["google/protobuf/any.proto"],
        syntax="proto3",
    )
    status = fd.message_type.add(name="Status")
    status.field.add(name="code", number=1, type=_F.TYPE_INT32, label=_F.LABEL_OPTIONAL)
    status.field.add(name="message", number=2, type=_F.TYPE_STRING, label=_F.LABEL_OPTIONAL)
    status.field.add(
        name="details",
        number=3,
        type=_F.TYPE_MESSAGE,
        type_name=".google.protobuf.Any",
        label=_F.LABEL_REPEATED,
    )
    bad = fd.message_type.add(name="BadRequest")
    violation = bad.nested_type.add(name="FieldViolation")
    violation.field.add(name="field", number=1, type=_F.TYPE_STRING, label=_F.LABEL_OPTIONAL)
    violation.field.add(name="description", number=2, type=_F.TYPE_STRING, label=_F.LABEL_OPTIONAL)
    bad.field.add(
        name="field_violations",
        number=1,
        type=_F.TYPE_MESSAGE,
        type_name=".google.rpc.BadRequest.FieldViolation",
        label=_F.LABEL_REPEATED,
    )
    pool.Add(fd)
    return pool


_POOL = _build_pool()
Status = message_factory.GetMessageClass(_POOL.FindMessageTypeByName("google.rpc.Status"))
BadRequest = message_factory.GetMessageClass(_POOL.FindMessageTypeByName("google.rpc.BadRequest"))


def bad_request_field(trailing_metadata) -> str | None:
    """The first field a BadRequest detail names in a call's trailing metadata, if any."""
    for key, value in trailing_metadata or ():
        if key != DETAILS_KEY:
            continue
        for detail in Status.FromString(value).details:
            if detail.type_url.rsplit("/", 1)[-1] == "google.rpc.BadRequest":
                violations = BadRequest.FromString(detail.value).field_violations
                if violations:
                    return violations[0].field
    return None
