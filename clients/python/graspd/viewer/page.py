"""The viewer's page: one HTML file whose script and style are inline, so it needs nothing
from the internet. Served, it asks its server for the scenes; exported (``--html``), the scenes
are inside it as JSON and it opens from the disk with no server."""

from __future__ import annotations

import html
import json
from importlib import resources

from graspd.viewer.scene import Scene


def _static(name: str) -> str:
    return resources.files("graspd.viewer").joinpath("static", name).read_text(encoding="utf-8")


def _json_in_script(data: object) -> str:
    """JSON that a <script> element holds as data: '</' and '<!--' cannot end it early."""
    return (
        json.dumps(data, separators=(",", ":"))
        .replace("<", "\\u003c")
        .replace(">", "\\u003e")
        .replace("&", "\\u0026")
    )


def page_html(title: str = "", scenes: list[tuple[str, Scene]] | None = None) -> str:
    """The page; with ``scenes`` (label, scene), a self-contained file that holds them."""
    embedded = ""
    if scenes is not None:
        data = {
            "title": title,
            "scenes": [{"label": label, "scene": s.to_json()} for label, s in scenes],
        }
        embedded = (
            '<script type="application/json" id="graspd-scenes">'
            + _json_in_script(data)
            + "</script>"
        )
    return (
        _static("viewer.html")
        .replace("{{TITLE}}", html.escape(title or "graspd viewer"))
        .replace("{{STYLE}}", _static("viewer.css"))
        .replace("{{SCENES}}", embedded)
        .replace("{{SCRIPT}}", _static("viewer.js"))
    )
