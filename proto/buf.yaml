# buf v2 module: the schema every graspd service and client compiles from.
version: v2
modules:
  - path: .
lint:
  use:
    - STANDARD
breaking:
  use:
    - FILE
