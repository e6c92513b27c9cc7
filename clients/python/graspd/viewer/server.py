"""The viewer's web server: the page, and the scenes as JSON, from the Python standard library
(the SDK adds no web framework for it).

GET /                  the page (graspd/viewer/static, one HTML file with its script inline)
GET /api/scenes        {"version": n, "live": bool, "title", "scenes": [{"index", "label"}]}; the
                       version grows with each scene added, so a page following a live run
                       polls it
GET /api/scenes/<i>    scene i as the page's JSON (graspd.viewer.scene.Scene.to_json)

It listens on 127.0.0.1 unless told otherwise; beyond loopback it needs a token, which every
request must carry (``?token=`` on the page's address, which the page passes on, or an
``Authorization: Bearer`` header), as the services do.
"""

from __future__ import annotations

import errno
import hmac
import json
import threading
from collections import OrderedDict
from collections.abc import Callable
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import parse_qs, urlsplit

from graspd.schema.errors import InvalidArgumentError
from graspd.viewer.page import page_html
from graspd.viewer.scene import Scene

LOOPBACK = ("127.0.0.1", "localhost", "::1")
CACHED_JSON = 4  # scenes whose JSON is kept (a 75,000-point scene's is about 1.7 MB)


class SceneGone(LookupError):
    """A live viewer's scene dropped to bound its memory."""


class ViewerServer:
    """Serves the scenes added to it; ``add`` may be called while it serves (a live run)."""

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 8090,
        token: str | None = None,
        title: str = "",
        live: bool = False,
        max_held: int = 40,
    ) -> None:
        """``live``: scenes keep coming (a clutter run): the page polls for them and shows each
        new one while its "follow" box is ticked. Memory stays bounded however long the run:
        at most ``max_held`` scenes added as objects are kept (older ones are dropped, their
        labels kept; a scene added as a loader, a recorded file, costs nothing until asked
        for), and the JSON of the last few scenes asked for."""
        if host not in LOOPBACK and not token:
            raise InvalidArgumentError(
                "--host",
                f"{host} is beyond loopback: give a --token (or GRASPD_VIEWER_TOKEN) that every "
                "request must carry",
            )
        self.token = token or None
        self.title = title
        self.live = live
        self._lock = threading.Lock()
        self.max_held = max_held
        self._entries: list[tuple[str, Callable[[], Scene] | Scene | None]] = []
        self._cache: OrderedDict[int, bytes] = OrderedDict()
        self._thread: threading.Thread | None = None
        try:
            self.httpd = ThreadingHTTPServer((host, port), _handler(self))
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise InvalidArgumentError(
                    "--port", f"{host}:{port} is in use: pick another --port (0: any free one)"
                ) from None
            raise InvalidArgumentError("--host", f"cannot listen on {host}:{port}: {exc}") from None
        self.httpd.daemon_threads = True

    @property
    def url(self) -> str:
        host, port = self.httpd.server_address[:2]
        shown = f"[{host}]" if ":" in host else host
        return f"http://{shown}:{port}/" + (f"?token={self.token}" if self.token else "")

    def add(self, label: str, scene: Scene | Callable[[], Scene]) -> int:
        """Add a scene (or a function that loads it when first asked for); its index."""
        with self._lock:
            self._entries.append((label, scene))
            held = [i for i, (_, e) in enumerate(self._entries) if isinstance(e, Scene)]
            for i in held[: max(0, len(held) - self.max_held)]:
                self._entries[i] = (self._entries[i][0], None)
            return len(self._entries) - 1

    def __len__(self) -> int:
        return len(self._entries)

    def listing(self) -> dict:
        with self._lock:
            labels = [label for label, _ in self._entries]
        return {
            "version": len(labels),
            "title": self.title,
            "live": self.live,
            "scenes": [{"index": i, "label": s} for i, s in enumerate(labels)],
        }

    def scene_json(self, index: int) -> bytes:
        with self._lock:
            if index in self._cache:
                self._cache.move_to_end(index)
                return self._cache[index]
            entry = self._entries[index][1]
        if entry is None:
            raise SceneGone(
                f"scene {index} is no longer held (the viewer keeps the last {self.max_held}; "
                "graspd bench clutter --record-scenes keeps every one)"
            )
        scene = entry if isinstance(entry, Scene) else entry()
        body = json.dumps(scene.to_json(), separators=(",", ":")).encode()
        with self._lock:
            self._cache[index] = body
            while len(self._cache) > CACHED_JSON:
                self._cache.popitem(last=False)
        return body

    def start(self) -> ViewerServer:
        self._thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)
        self._thread.start()
        return self

    def serve_forever(self) -> None:
        self.httpd.serve_forever()

    def close(self) -> None:
        if self._thread is not None:
            self.httpd.shutdown()
            self._thread.join(5.0)
        self.httpd.server_close()

    def __enter__(self) -> ViewerServer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _handler(viewer: ViewerServer) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        server_version = "graspd-viewer"

        def log_message(self, format: str, *args) -> None:  # quiet: the CLI prints the URL
            pass

        def _send(self, status: int, body: bytes, content_type: str) -> None:
            self.send_response(status)
            self.send_header("Content-Type", content_type)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            if self.command != "HEAD":
                self.wfile.write(body)

        def _error(self, status: HTTPStatus, message: str) -> None:
            body = json.dumps({"error": message}).encode()
            self._send(status, body, "application/json")

        def _authorized(self, query: dict) -> bool:
            if viewer.token is None:
                return True
            given = (query.get("token") or [""])[0]
            header = self.headers.get("Authorization", "")
            if header.startswith("Bearer "):
                given = header[len("Bearer ") :]
            return hmac.compare_digest(given.encode(), viewer.token.encode())

        def do_GET(self) -> None:
            url = urlsplit(self.path)
            if not self._authorized(parse_qs(url.query)):
                self._error(HTTPStatus.UNAUTHORIZED, "this viewer needs its token (?token=)")
                return
            path = url.path.rstrip("/") or "/"
            if path in ("/", "/index.html"):
                self._send(HTTPStatus.OK, page_html(title=viewer.title).encode(), "text/html")
            elif path == "/api/scenes":
                body = json.dumps(viewer.listing()).encode()
                self._send(HTTPStatus.OK, body, "application/json")
            elif path.startswith("/api/scenes/"):
                tail = path.removeprefix("/api/scenes/")
                if not tail.isdigit() or int(tail) >= len(viewer):
                    self._error(HTTPStatus.NOT_FOUND, f"no scene {tail!r} ({len(viewer)} scenes)")
                    return
                try:
                    body = viewer.scene_json(int(tail))
                except InvalidArgumentError as exc:  # a recorded scene that does not load
                    self._error(HTTPStatus.UNPROCESSABLE_ENTITY, str(exc))
                    return
                except SceneGone as exc:
                    self._error(HTTPStatus.GONE, str(exc))
                    return
                self._send(HTTPStatus.OK, body, "application/json")
            elif path == "/favicon.ico":
                self._send(HTTPStatus.NO_CONTENT, b"", "image/x-icon")
            else:
                self._error(HTTPStatus.NOT_FOUND, f"no page {url.path}")

        do_HEAD = do_GET

    return Handler
