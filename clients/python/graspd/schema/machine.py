"""What a figure was measured on: the CPU, its vector instruction sets and package versions.

Read from /proc/cpuinfo and the installed packages' metadata, without importing torch or any
other heavy package, so the SDK can record it beside a clutter run as cheaply as a benchmark.
"""

from __future__ import annotations

import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path

# The instruction sets that decide which kernels oneDNN and OpenVINO use, in the order a
# reader compares machines by: AMX and AVX512-BF16 compute bfloat16 natively.
ISA_FLAGS = {
    "amx": ("amx_bf16", "amx_tile", "amx_int8"),
    "avx512_bf16": ("avx512_bf16",),
    "avx512": ("avx512f",),
    "avx2": ("avx2",),
    "fma": ("fma",),
}
PACKAGES = ("numpy", "torch", "openvino", "open3d", "pybullet", "grpcio", "protobuf", "graspd")


def _cpuinfo() -> tuple[str, set[str]]:
    model, flags = platform.processor() or platform.machine(), set()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            key = key.strip()
            if key == "model name" and model in ("", platform.machine(), platform.processor()):
                model = value.strip()
            elif key == "flags" and not flags:
                flags = set(value.split())
    except OSError:
        pass
    return model, flags


def cpu_info() -> dict:
    """{"model", "isa": [the ISA_FLAGS names this CPU has], "cpus", "arch"}."""
    model, flags = _cpuinfo()
    isa = [name for name, needs in ISA_FLAGS.items() if any(f in flags for f in needs)]
    affinity = getattr(os, "sched_getaffinity", None)
    return {
        "model": model,
        "isa": isa,
        "cpus": len(affinity(0)) if affinity else os.cpu_count(),
        "arch": platform.machine(),
    }


def cpu_line(info: dict | None = None) -> str:
    """One line for a table: "AMD EPYC (avx2, fma), 2 CPUs"."""
    info = info or cpu_info()
    return f"{info['model']} ({', '.join(info['isa']) or 'no AVX'}), {info['cpus']} CPUs"


def versions(packages: tuple[str, ...] = PACKAGES) -> dict[str, str | None]:
    """Installed version of each package (None: not installed), and Python's."""
    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in packages:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def git_commit(root: str | Path | None = None) -> str | None:
    """The checkout's commit (with "+dirty" when it has uncommitted changes), or None."""
    cwd = Path(root) if root else Path(__file__).resolve().parent
    try:
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True, text=True, timeout=10
        )
        if head.returncode != 0:
            return None
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=cwd,
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


def machine_line() -> str:
    """The benchmarks' machine line: CPU model and instruction sets, CPUs, Python."""
    return f"{cpu_line()}, {platform.machine()}, Python {platform.python_version()}"


def machine_record() -> dict:
    """cpu_info, versions and the commit together: the "machine" of a record's manifest."""
    return {"cpu": cpu_info(), "versions": versions(), "commit": git_commit()}


def benchmark_fields() -> dict:
    """The fields every benchmark's JSON carries about its machine: "machine" (one line),
    "cpu" (cpu_info), "versions" and the "commit" it ran at."""
    return {
        "machine": machine_line(),
        "cpu": cpu_info(),
        "versions": versions(),
        "commit": git_commit(),
    }
