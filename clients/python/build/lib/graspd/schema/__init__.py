"""The schema layer: what the SDK and the services share, and nothing else.

- ``graspd.v1``: the generated protobuf/gRPC stubs of proto/graspd/v1;
- ``wire``: numpy <-> protobuf conversions, so a field is encoded and decoded in one place;
- ``errors``: the errors that map to google.rpc.Status codes on both sides of the wire;
- ``transforms``: the quaternion convention (x, y, z, w) of every pose on the wire;
- ``files``: atomic writes, so that a record either is fully there or not at all.

It imports numpy, protobuf and grpcio only; the services import this layer and never the
SDK's clients, and the SDK never imports the services (docs/architecture.md).
"""
