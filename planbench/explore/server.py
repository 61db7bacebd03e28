"""Serving the app: bind first (a busy port is one line), print the URL, stop cleanly on Ctrl-C and SIGTERM."""
from __future__ import annotations

import errno
import os
import signal
import sys
import threading
from typing import TextIO

from planbench.errors import PlanbenchError


class ServeError(PlanbenchError):
    """The explorer could not listen where it was asked (a busy port, an unknown host)."""


def _warm_oracle() -> None:
    """Load the plugins and compile the oracle once in the background, so the first problem view is quick."""
    try:
        import numpy as np

        from planbench.explore.data import _oracle_cells

        _oracle_cells(np.zeros((2, 2), dtype=bool).tobytes(), (2, 2), "no-cut", (0, 0), (1, 1))
    except Exception:  # warming is an optimisation; a problem view reports its own errors
        pass


def _own_stdout() -> TextIO:
    """A second handle on the current stdout, which plugin loading cannot redirect (it swaps fd 1 and sys.stdout)."""
    import io

    try:
        sys.stdout.flush()
        return open(os.dup(sys.stdout.fileno()), "w", buffering=1, encoding="utf-8")
    except (io.UnsupportedOperation, AttributeError, OSError):  # a captured stdout (tests): print to it directly
        return sys.stdout


def serve(app, host: str, port: int, out: TextIO | None = None) -> int:
    """Run the app's WSGI server until Ctrl-C or SIGTERM; 0 when it stopped as asked."""
    import logging

    from werkzeug.serving import make_server

    logging.getLogger("werkzeug").setLevel(logging.WARNING)  # no line per request: the terminal keeps the URL in view

    import socket

    try:  # bind here, so a busy port is our one line and not werkzeug's exit
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        sock = socket.create_server((host, port), family=family)
    except OSError as exc:
        why = str(exc.strerror or exc).split(" (while")[0]
        hint = "another program (an explorer?) uses it; pick another with --port" if exc.errno == errno.EADDRINUSE else \
            "check --host and --port"
        raise ServeError(f"cannot listen on {host}:{port}: {why}; {hint}") from None
    with sock:  # free again for werkzeug to bind (port 0: the free port the probe found)
        port = sock.getsockname()[1]
    try:
        srv = make_server(host, port, app.server, threaded=True)
    except (OSError, SystemExit):  # taken in the instant between the probe and werkzeug's bind
        raise ServeError(f"cannot listen on {host}:{port}: taken meanwhile; pick another with --port") from None
    if out is None:  # our own handle on stdout: loading the plugins (in the warming thread) points fd 1 at stderr a while
        out = _own_stdout()
    threading.Thread(target=_warm_oracle, daemon=True).start()

    def stop(signum, frame):  # SIGTERM: the same clean stop as Ctrl-C
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, stop)
    shown = f"[{host}]" if ":" in host else host
    print(f"planbench explore: serving http://{shown}:{srv.port}/ (Ctrl-C to stop)", file=out, flush=True)
    try:
        srv.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        srv.server_close()
        signal.signal(signal.SIGTERM, old)
    print("planbench explore: stopped", file=out, flush=True)
    return 0
