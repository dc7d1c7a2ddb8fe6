"""The lab's server: Starlette on uvicorn, bound to 127.0.0.1, one page and one websocket.

What a request can reach (docs/lab.md, "Security"):

- ``GET /?token=T``: the page (its HTML, CSS and JavaScript are the package's own files,
  inlined: nothing else is served and nothing is fetched from the network);
- ``/ws?token=T``: the websocket the page talks over (controls in, rendered images out);
- anything else is 404, before the token is looked at: no path from a request reaches
  the file system.

Every request must name the server as ``Host`` (``127.0.0.1:PORT`` or ``localhost:PORT``;
a DNS-rebinding page has its own name there), an ``Origin`` it sends must be the
server's own (a websocket must send one), and the token must be this run's (a
random one per run, compared in constant time). Refusals are 403 (a websocket
handshake is refused before it is accepted).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import secrets
import socket
import sys
import threading
from importlib import resources
from pathlib import Path
from urllib.parse import parse_qs

from . import engine

#: The paths the server answers; everything else is 404.
PATHS = ("/", "/ws")


def _page_html(token: str) -> str:
    static = resources.files("lightcheck.lab") / "static"
    html = (static / "lab.html").read_text(encoding="utf-8")
    css = (static / "lab.css").read_text(encoding="utf-8")
    js = (static / "lab.js").read_text(encoding="utf-8")
    return (
        html.replace("/*LAB_CSS*/", css)
        .replace("/*LAB_JS*/", js)
        .replace("LAB_TOKEN", json.dumps(token)[1:-1])
    )


class Guard:
    """ASGI middleware: only our paths, only our Host and Origin, only with this run's token."""

    def __init__(self, app, port: int, token: str):
        self.app = app
        self.token = token
        self.hosts = {f"127.0.0.1:{port}", f"localhost:{port}"}
        self.origins = {f"http://{h}" for h in self.hosts}

    def verdict(self, scope) -> int:
        """0 (let it through), 404 or 403."""
        if scope["path"] not in PATHS:
            return 404
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        if headers.get("host") not in self.hosts:
            return 403
        origin = headers.get("origin")
        if (origin is None and scope["type"] == "websocket") or (
            origin is not None and origin not in self.origins
        ):
            return 403
        token = parse_qs(scope.get("query_string", b"").decode("latin-1")).get("token", [""])[0]
        if not secrets.compare_digest(token.encode(), self.token.encode()):
            return 403
        return 0

    async def __call__(self, scope, receive, send):
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        status = self.verdict(scope)
        if not status:
            return await self.app(scope, receive, send)
        if scope["type"] == "websocket":
            await receive()  # websocket.connect
            await send({"type": "websocket.close", "code": 1008})
            return
        body = b"not found\n" if status == 404 else b"forbidden\n"
        await send(
            {
                "type": "http.response.start",
                "status": status,
                "headers": [(b"content-type", b"text/plain"), (b"content-length", str(len(body)).encode())],
            }
        )
        await send({"type": "http.response.body", "body": body})


class Lab:
    """One lab server for one scene: ``Lab(scene).url``; ``serve()`` blocks, ``start()`` runs it
    on a thread (tests), ``stop()`` ends it.

    ``passes``: how many passes of ``engine.PASS_SPP`` samples a Monte Carlo reference takes.
    ``port`` 0 picks a free one; the socket is bound at construction (127.0.0.1 only),
    so :attr:`url` is known (and connectable) before the server runs. ``worker``: the
    render thread and background processes to use (tests; by default a new
    ``engine.Worker``, made here, so its processes start while the page loads). The processes
    are spawned, which imports the program's main module again: a script that makes a
    ``Lab`` keeps its work under ``if __name__ == "__main__":`` (the command does).
    """

    def __init__(
        self,
        scene,
        *,
        port: int = 0,
        resolution=engine.RESOLUTION,
        glsl: bool = False,
        save_to: Path | None = None,
        passes: int = engine.REFERENCE_PASSES,
        worker: engine.Worker | None = None,
    ):
        self.scene = scene
        self.passes = passes
        self.resolution = tuple(resolution)
        self.glsl = glsl
        self.save_to = Path(save_to) if save_to is not None else None
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self.sock.bind(("127.0.0.1", port))
            self.sock.listen(128)  # connections wait in the backlog until the server runs
        except OSError:
            self.sock.close()
            raise
        self.port = self.sock.getsockname()[1]
        self.token = secrets.token_urlsafe(24)
        self.url = f"http://127.0.0.1:{self.port}/?token={self.token}"
        self.worker = worker or engine.Worker()
        self.pages: set[engine.Page] = set()
        self.server = None
        self._thread: threading.Thread | None = None

    # -- the app -------------------------------------------------------------------------
    def app(self):
        from starlette.applications import Starlette
        from starlette.responses import HTMLResponse
        from starlette.routing import Route, WebSocketRoute
        from starlette.websockets import WebSocketDisconnect

        html = _page_html(self.token)

        async def page(request):
            return HTMLResponse(
                html,
                headers={
                    "Cache-Control": "no-store",
                    "Referrer-Policy": "no-referrer",
                    "Content-Security-Policy": "default-src 'none'; img-src data:; style-src 'unsafe-inline'; "
                    "script-src 'unsafe-inline'; connect-src 'self'",
                },
            )

        async def ws(websocket):
            await websocket.accept()
            lock = asyncio.Lock()

            async def send(message):
                async with lock:
                    await websocket.send_text(engine.dumps(message))

            tab = engine.Page(
                self.scene,
                self.worker,
                send,
                resolution=self.resolution,
                glsl_on=self.glsl,
                save_to=self.save_to,
                passes=self.passes,
            )
            self.pages.add(tab)
            task = None
            try:
                await tab.hello()  # before any image
                task = asyncio.create_task(self._run_page(tab))
                while True:
                    text = await websocket.receive_text()
                    try:
                        message = json.loads(text)
                    except ValueError:
                        message = None
                    if not isinstance(message, dict):
                        await tab.error("a request is one JSON object")
                        continue
                    try:
                        await tab.handle(message)
                    except (WebSocketDisconnect, RuntimeError):
                        raise
                    except Exception as exc:  # a request we did not foresee: one message, live on
                        await tab.error(f"{message.get('op')!s:.40}: {type(exc).__name__}: {exc}")
            except (WebSocketDisconnect, RuntimeError):
                pass
            finally:
                tab.close()
                if task is not None:
                    task.cancel()
                    with contextlib.suppress(BaseException):
                        await task
                self.pages.discard(tab)

        routes = [Route("/", page), WebSocketRoute("/ws", ws)]
        return Guard(Starlette(routes=routes), self.port, self.token)

    @staticmethod
    async def _run_page(tab) -> None:
        try:
            await tab.run()
        except asyncio.CancelledError:
            raise
        except Exception as exc:  # the tab is gone (a send on a closed socket) or a bug: say it
            if not isinstance(exc, (RuntimeError, ConnectionError)) or "close" not in str(exc).lower():
                print(f"lightcheck lab: {type(exc).__name__}: {exc}", file=sys.stderr)

    def _server(self):
        import uvicorn

        class Server(uvicorn.Server):
            # lightcheck's own handlers (lightcheck.interrupts) answer Ctrl-C: exit 130, one line
            @contextlib.contextmanager
            def capture_signals(self):
                yield

        config = uvicorn.Config(self.app(), log_level="warning", lifespan="off", ws="auto", access_log=False)
        return Server(config)

    # -- running -------------------------------------------------------------------------
    def serve(self) -> None:
        """Serve until stopped (blocks)."""
        self.server = self._server()
        try:
            self.server.run(sockets=[self.sock])
        finally:
            self.worker.close()

    def start(self, timeout: float = 30.0) -> "Lab":
        """Serve on a thread; returns once the server accepts connections."""
        self.server = self._server()
        self._thread = threading.Thread(
            target=self.server.run, kwargs={"sockets": [self.sock]}, name="lightcheck-lab-server", daemon=True
        )
        self._thread.start()
        for _ in range(int(timeout * 100)):
            if self.server.started:
                return self
            if not self._thread.is_alive():
                raise RuntimeError("lightcheck lab: the server did not start")
            threading.Event().wait(0.01)
        raise RuntimeError("lightcheck lab: the server did not start in time")

    def stop(self) -> None:
        if self.server is not None:
            self.server.should_exit = True
        if self._thread is not None:
            self._thread.join(timeout=30)
        self.worker.close()
        self.sock.close()
