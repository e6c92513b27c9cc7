"""The committed stubs match the .proto files, and the schema follows the project's rules."""

from __future__ import annotations

import filecmp
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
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


def test_schema_style():
    """buf's style: package graspd.v1, services named *Service, one request/response per RPC."""
    for proto in gen_proto.proto_files():
        text = proto.read_text()
        assert "package graspd.v1;" in text, proto
        for service in re.findall(r"service (\w+)", text):
            assert service.endswith("Service"), service
        for name, req, resp in re.findall(r"rpc (\w+)\((\w+)\) returns \((\w+)\)", text):
            assert req == f"{name}Request" and resp == f"{name}Response", name
