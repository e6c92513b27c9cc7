"""One output rule for every command.

``--json`` alone writes the result as JSON to standard output, ``--json FILE`` writes it to
FILE atomically; with either, nothing else goes to standard output. Progress and notes go to
standard error: a progress bar on a terminal (when tqdm is installed), plain lines otherwise,
so a log or a pipe reads them line by line.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from graspd.schema.files import write_atomic

STDOUT = "-"


def add_json_argument(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument(
        "--json",
        nargs="?",
        const=STDOUT,
        metavar="FILE",
        help=f"write {what} as JSON: to standard output with --json alone, else to FILE "
        "(atomically); then nothing else goes to standard output",
    )


def emit_json(target: str, doc: Any) -> None:
    """Write doc where --json said: standard output ("-") or a file, atomically."""
    if target == STDOUT:
        sys.stdout.write(json.dumps(doc) + "\n")
        sys.stdout.flush()
        return
    write_atomic(target, json.dumps(doc, indent=1))
    note(f"wrote {target}")


def note(message: str) -> None:
    """A line for the person at the terminal, on standard error."""
    print(message, file=sys.stderr, flush=True)


class Progress:
    """Progress over ``total`` steps: a tqdm bar on a terminal, plain lines on stderr
    otherwise. ``step(message)`` advances by one; ``say(message)`` only reports."""

    def __init__(self, total: int | None, description: str) -> None:
        self._bar = None
        if sys.stderr.isatty():
            try:
                from tqdm import tqdm
            except ImportError:
                tqdm = None
            if tqdm is not None:
                self._bar = tqdm(total=total, desc=description, file=sys.stderr, leave=True)

    def say(self, message: str) -> None:
        if self._bar is not None:
            self._bar.set_postfix_str(message[-60:])
        else:
            note(message)

    def step(self, message: str | None = None) -> None:
        if message:
            self.say(message)
        if self._bar is not None:
            self._bar.update(1)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
