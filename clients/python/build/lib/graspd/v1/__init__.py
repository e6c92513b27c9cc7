"""Generated protobuf/gRPC stubs of proto/graspd/v1 (scripts/gen_proto.py)."""
