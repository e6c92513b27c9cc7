"""The in-process commands, which the services add to ``graspd`` when they are installed.

The SDK never imports the services: it asks the entry-point group ``graspd.commands`` for
``register(subparsers, hooks)`` functions (the services' pyproject.toml names them). A command
whose provider is not installed still appears, and says which install it needs.
"""

from __future__ import annotations

import argparse
from importlib.metadata import entry_points

GROUP = "graspd.commands"
# command -> the services' extra that provides it
LOCAL_COMMANDS = {
    "candidates": "detection",
    "demo-scan": "detection",
    "dataset": "train",
    "train": "train",
    "evaluate": "train",
    "calibrate": "train",
}


def install_hint(extra: str) -> str:
    return (
        f"install graspd's services with the {extra!r} extra: from the repository root, "
        f"pip install ./clients/python '.[{extra}]'"
    )


def register_plugins(sub: argparse._SubParsersAction, hooks: dict) -> None:
    for ep in sorted(entry_points(group=GROUP), key=lambda e: e.name):
        ep.load()(sub, hooks)
    for name, extra in LOCAL_COMMANDS.items():
        if name not in sub.choices:
            _add_missing(sub, name, extra)


def _add_missing(sub: argparse._SubParsersAction, name: str, extra: str) -> None:
    # No option prefix: whatever follows the command is taken as is, to be refused below.
    p = sub.add_parser(
        name,
        help=f"(not installed: needs the services' {extra!r} extra)",
        prefix_chars="\0",
        add_help=False,
    )
    p.add_argument("rest", nargs="*", help=argparse.SUPPRESS)

    def missing(args: argparse.Namespace) -> int:
        raise SystemExit(
            f"graspd: error: graspd {name} runs in this process; {install_hint(extra)}"
        )

    p.set_defaults(fn=missing)
