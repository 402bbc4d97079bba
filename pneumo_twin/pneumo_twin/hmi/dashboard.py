"""The dashboard's HTTP server: the static files of ``hmi/static``, nothing else.

The page reads the live data itself from the bridge's Foxglove WebSocket (there is no second
data path); this server only hands out ``index.html``, its script and style sheet, with the
WebSocket port written into ``index.html`` (``<meta name="pneumo-ws-port">``). It is a minimal
HTTP/1.1 server on the bridge's asyncio loop (GET and HEAD, one request per connection), so it
adds no thread.

Offers: DashboardHttp, STATIC_DIR, STATIC_FILES.
"""

from __future__ import annotations

import asyncio
from pathlib import Path

__all__ = ["DashboardHttp", "STATIC_DIR", "STATIC_FILES"]

STATIC_DIR = Path(__file__).resolve().parent / "static"
STATIC_FILES = {
    "/index.html": ("index.html", "text/html; charset=utf-8"),
    "/dashboard.js": ("dashboard.js", "text/javascript; charset=utf-8"),
    "/cdr.js": ("cdr.js", "text/javascript; charset=utf-8"),
    "/dashboard.css": ("dashboard.css", "text/css; charset=utf-8"),
}
"""URL path -> (file in ``STATIC_DIR``, content type); ``/`` is ``/index.html``."""
WS_PORT_PLACEHOLDER = "__PNEUMO_WS_PORT__"
REQUEST_TIMEOUT = 5.0   # [s] to receive a request's head
MAX_HEAD = 16384        # [B] largest request head accepted


class DashboardHttp:
    """Serve the dashboard's static files.

    Parameters
    ----------
    websocket_port : int
        The bridge's WebSocket port, written into ``index.html``.
    static_dir : path, optional
        Where the files are (default ``STATIC_DIR``).
    """

    def __init__(self, websocket_port, static_dir=None):
        directory = Path(static_dir) if static_dir else STATIC_DIR
        self.files = {}
        for path, (name, content_type) in STATIC_FILES.items():
            body = (directory / name).read_bytes()
            if name == "index.html":
                body = body.replace(WS_PORT_PLACEHOLDER.encode(), str(websocket_port).encode())
            self.files[path] = (body, content_type)
        self.files["/"] = self.files["/index.html"]
        self.requests = 0
        self._server = None

    async def start(self, host, port):
        """Listen on ``host:port`` (0: any free port); return the bound port."""
        self._server = await asyncio.start_server(self._handle, host, port)
        return self._server.sockets[0].getsockname()[1]

    async def close(self):
        if self._server is not None:
            self._server.close()
            await self._server.wait_closed()
            self._server = None

    def response(self, method, target):
        """``(status line, headers, body)`` for a request (plain function, testable alone)."""
        path = target.split("?", 1)[0].split("#", 1)[0]
        if method not in ("GET", "HEAD"):
            return "405 Method Not Allowed", {"Allow": "GET, HEAD"}, b"method not allowed\n"
        if path not in self.files:
            return "404 Not Found", {"Content-Type": "text/plain"}, b"not found\n"
        body, content_type = self.files[path]
        return "200 OK", {"Content-Type": content_type, "Cache-Control": "no-cache"}, body

    async def _handle(self, reader, writer):
        try:
            head = await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), REQUEST_TIMEOUT)
            parts = head.split(b"\r\n", 1)[0].decode("latin-1").split()
            method, target = (parts[0], parts[1]) if len(parts) >= 2 else ("", "")
            status, headers, body = self.response(method, target)
            self.requests += 1
            lines = [f"HTTP/1.1 {status}", f"Content-Length: {len(body)}",
                     "Connection: close", *(f"{k}: {v}" for k, v in headers.items())]
            writer.write(("\r\n".join(lines) + "\r\n\r\n").encode("latin-1"))
            if method != "HEAD":
                writer.write(body)
            await writer.drain()
        except (TimeoutError, asyncio.IncompleteReadError, asyncio.LimitOverrunError,
                ConnectionError):
            pass
        finally:
            writer.close()
            try:
                await writer.wait_closed()
            except ConnectionError:
                pass
