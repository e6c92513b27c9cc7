"""Compile proto/graspd/v1/*.proto into Python stubs under clients/python/graspd/v1.

    python scripts/gen_proto.py [--out DIR]

The stubs are committed (a fresh machine needs no protoc to run the services); the test
tests/test_proto.py regenerates them into a temporary folder and fails if they differ, so a
schema change without regenerated stubs cannot land. They live in the graspd package as
graspd.v1 because protoc names imports after the proto package (`from graspd.v1 import ...`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PROTO_ROOT = ROOT / "proto"
DEFAULT_OUT = ROOT / "clients" / "python"


def proto_files() -> list[Path]:
    return sorted((PROTO_ROOT / "graspd" / "v1").glob("*.proto"))


def generate(out: Path) -> list[Path]:
    """Write the stubs under out/graspd/v1 and return their paths."""
    import grpc_tools
    from grpc_tools import protoc

    include = Path(grpc_tools.__file__).parent / "_proto"
    files = [str(p.relative_to(PROTO_ROOT)) for p in proto_files()]
    out.mkdir(parents=True, exist_ok=True)
    args = [
        "protoc",
        f"-I{PROTO_ROOT}",
        f"-I{include}",
        f"--python_out={out}",
        f"--pyi_out={out}",
        f"--grpc_python_out={out}",
        *files,
    ]
    if protoc.main(args) != 0:
        raise SystemExit("protoc failed")
    pkg = out / "graspd" / "v1"
    init = pkg / "__init__.py"
    if not init.exists():
        init.write_text(
            '"""Generated protobuf/gRPC stubs of proto/graspd/v1 (scripts/gen_proto.py)."""\n'
        )
    return sorted(
        p for p in pkg.iterdir() if p.name != "__init__.py" and p.suffix in {".py", ".pyi"}
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = p.parse_args(argv)
    for path in generate(args.out):
        print(path.relative_to(args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
