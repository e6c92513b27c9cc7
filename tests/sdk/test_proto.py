"""The committed stubs match the .proto files.

The schema's style and compatibility are buf's to check: `buf lint` (STANDARD rules) and
`buf breaking` against the v0.1.0 schema run in scripts/static-checks.sh (`make check`, CI).
"""

from __future__ import annotations

import filecmp
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

import gen_proto  # noqa: E402


def test_committed_stubs_are_regenerated(tmp_path):
    fresh = gen_proto.generate(tmp_path)
    committed = ROOT / "clients" / "python" / "graspd" / "v1"
    assert fresh, "protoc produced nothing"
    for path in fresh:
        mine = committed / path.name
        assert mine.is_file(), f"{mine} missing: run python scripts/gen_proto.py"
        assert filecmp.cmp(path, mine, shallow=False), f"{mine} is stale: run scripts/gen_proto.py"
    extra = {p.name for p in committed.glob("*_pb2*.py*")} - {p.name for p in fresh}
    assert not extra, f"stubs of no .proto file: {sorted(extra)}"
