"""Which extra a command needs, said plainly when it is missing."""

from __future__ import annotations

import importlib.util


def require(command: str, extra: str, modules: tuple[str, ...]) -> None:
    """Exit with a message naming the extra when one of ``modules`` is not installed."""
    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        raise SystemExit(
            f"graspd: error: graspd {command} needs the services' {extra!r} extra "
            f"(missing: {', '.join(missing)}); from the repository root: "
            f"pip install ./clients/python '.[{extra}]'"
        )
