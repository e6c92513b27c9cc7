# buf v2 module: the schema every graspd service and client compiles from.
# Checked by scripts/static-checks.sh (`make check`, CI):
#   buf lint proto                                              (STANDARD, no exceptions)
#   buf breaking proto --against proto/baseline/v0.1.0.binpb    (FILE)
# proto/baseline/v0.1.0.binpb is the schema as tagged v0.1.0, built once with
#   buf build '.git#tag=v0.1.0,subdir=proto' -o proto/baseline/v0.1.0.binpb
# and committed, because a CI clone may carry no tags; where the tag is present the script
# also checks the image still matches it. New inputs are new fields: FILE refuses a field's
# move into a oneof, a rename, a renumbering and a change of type or JSON name.
version: v2
modules:
  - path: .
lint:
  use:
    - STANDARD
breaking:
  use:
    - FILE
