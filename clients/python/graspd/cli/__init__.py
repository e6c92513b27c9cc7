"""The ``graspd`` command.

graspd detect SCAN [--server ADDR]  scored grasps of a point-cloud file (--json, --png)
graspd bench clutter                the paper's clutter-removal protocol against the services
graspd bench summarize DIR...       recorded runs (different seeds) pooled, with 95% intervals
graspd bench compare A B            two recorded runs on the same seeds, paired difference
graspd demo                         start the three services, clear one tray (active), stop
graspd view SCAN|RUN_DIR            the grasps (and their plans) in 3D in a browser, or --html

With graspd's services installed (pip install ./clients/python '.[detection]' and so on, from
the repository root) it also runs in this process: candidates, demo-scan, detect without
--server, dataset, train, evaluate, calibrate.

Output: --json alone writes JSON to standard output, --json FILE to FILE; progress and notes
go to standard error.
"""

from __future__ import annotations

import argparse
import sys

from graspd.cli import bench, demo, detect, view
from graspd.cli.plugins import register_plugins
from graspd.schema.errors import InvalidArgumentError


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="graspd", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = p.add_subparsers(dest="command", required=True)
    hooks: dict = {}
    for group in (detect, bench, demo, view):
        group.register(sub, hooks)
    register_plugins(sub, hooks)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.fn(args)
    except InvalidArgumentError as exc:
        print(f"graspd: error: {exc}", file=sys.stderr)
        return 2
