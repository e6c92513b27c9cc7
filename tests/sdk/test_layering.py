"""The packages' dependency graph (docs/architecture.md), checked on the source: the SDK never
imports the services; the services import the SDK's schema layer only; the schema layer needs
numpy, protobuf and grpcio alone; and the SDK's commands load none of the heavy libraries."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.paths import ROOT

SDK = ROOT / "clients" / "python" / "graspd"
SERVICES = ROOT / "services"
HEAVY = ("torch", "open3d", "pybullet")
# The CLI plumbing the services' commands plug into (services/cli), besides the schema layer.
CLI_PLUGIN_API = ("graspd.cli.arguments", "graspd.cli.output")


def imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every import in a file, at any depth (lazy imports count too)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append((node.lineno, node.module))
    return out


def sources(root: Path, skip: str | None = None) -> list[Path]:
    return [p for p in sorted(root.rglob("*.py")) if skip is None or skip not in p.parts]


def test_the_sdk_never_imports_the_services():
    bad = [
        f"{p.relative_to(ROOT)}:{line} imports {m}"
        for p in sources(SDK)
        for line, m in imports(p)
        if m == "services" or m.startswith("services.")
    ]
    assert not bad, bad


def test_the_services_import_only_the_sdks_schema_layer():
    bad = []
    for p in sources(SERVICES):
        allowed = ("graspd.v1", "graspd.schema")
        if p.parent.name == "cli":
            allowed += CLI_PLUGIN_API
        for line, m in imports(p):
            if (m == "graspd" or m.startswith("graspd.")) and not m.startswith(allowed):
                bad.append(f"{p.relative_to(ROOT)}:{line} imports {m}")
    assert not bad, bad


def test_the_schema_layer_needs_numpy_protobuf_and_grpc_only():
    allowed = ("numpy", "google.protobuf", "grpc", "graspd.v1", "graspd.schema", "__future__")
    stdlib = sys.stdlib_module_names
    bad = [
        f"{p.relative_to(ROOT)}:{line} imports {m}"
        for p in sources(SDK / "schema")
        for line, m in imports(p)
        if not (m.startswith(allowed) or m.split(".")[0] in stdlib)
    ]
    assert not bad, bad


def _loaded_after(code: str) -> set[str]:
    probe = f"{code}\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))"
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, cwd=ROOT
    )
    assert out.returncode == 0, out.stderr[-2000:]
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


@pytest.mark.parametrize(
    "code",
    [
        "import graspd.client, graspd.clutter, graspd.cloud_files",
        # every command registered (the services' too), then summarize over a recorded run
        "from graspd.cli import main\n"
        "import contextlib, io\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        f"    assert main(['bench', 'summarize', {str(ROOT / 'results' / 'clutter' / 'active')!r},"
        " '--json']) == 0",
        "from graspd.cli import build_parser; build_parser().parse_args(['detect', 'x.pcd'])",
    ],
    ids=["import-sdk", "bench-summarize", "parse-detect"],
)
def test_sdk_commands_load_no_heavy_library(code):
    loaded = _loaded_after(code)
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))
