"""``python -m exo_vsa.viz._server``: meshcat's server, bound to one address, tied to its parent.

meshcat-python's ``ZMQWebSocketBridge`` binds ZeroMQ to its ``host`` but calls tornado's
``Application.listen(port)`` with no address, so the HTTP/websocket listener accepts connections
on every interface. This entry point passes the address to ``listen`` too, prints the URLs it
really serves (``zmq_url=...`` then ``web_url=...``), and exits when its parent process is gone
(meshcat's server survives a killed parent otherwise).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys

import tornado.ioloop
import tornado.web
from meshcat.servers import zmqserver

#: How often the server checks that its parent is alive [ms].
PARENT_CHECK_PERIOD_MS = 500


class _BoundApplication(tornado.web.Application):
    """A tornado application whose ``listen`` always binds ``bind_address``."""

    bind_address = "127.0.0.1"

    def listen(self, port, address=None, **kwargs):  # type: ignore[no-untyped-def, override]
        return super().listen(port, address=self.bind_address, **kwargs)


class BoundBridge(zmqserver.ZMQWebSocketBridge):
    """meshcat's bridge with its HTTP listener bound to ``host`` (not every interface)."""

    def make_app(self) -> tornado.web.Application:
        # The same routes as ZMQWebSocketBridge.make_app, on an application that binds `host`.
        static = {"path": zmqserver.VIEWER_ROOT, "default_filename": zmqserver.VIEWER_HTML}
        app = _BoundApplication(
            [
                (r"/static/(.*)", zmqserver.StaticFileHandlerNoCache, static),
                (r"/", zmqserver.WebSocketHandler, {"bridge": self}),
            ]
        )
        app.bind_address = self.host
        return app


def _make_bridge(host: str, port: int | None) -> BoundBridge:
    return BoundBridge(host=host, port=port)


def main(argv: list[str] | None = None) -> int:
    """Run the server until SIGTERM/SIGINT or until the parent process exits."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default loopback)")
    parser.add_argument("--port", type=int, default=None, help="HTTP port (default: from 7000)")
    parser.add_argument("--parent-pid", type=int, default=None, help="exit when this pid is gone")
    args = parser.parse_args(argv)
    bridge = _make_bridge(args.host, args.port)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    loop = tornado.ioloop.IOLoop.current()

    def stop(*_: object) -> None:
        loop.add_callback_from_signal(loop.stop)

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    if args.parent_pid is not None:

        def check_parent() -> None:
            if os.getppid() != args.parent_pid:
                loop.stop()

        tornado.ioloop.PeriodicCallback(check_parent, PARENT_CHECK_PERIOD_MS).start()
    loop.start()
    return 0


if __name__ == "__main__":
    sys.exit(main())
