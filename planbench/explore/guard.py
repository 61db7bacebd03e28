"""The live server's shield: a request for a path with dot segments (``..`` plain or percent-encoded) or a hand-made
callback with malformed values gets a 4xx and one log line, never a traceback or a file outside the package."""
from __future__ import annotations

import sys
from typing import Any, Callable
from urllib.parse import unquote

from werkzeug.exceptions import BadRequest, HTTPException, NotFound


class BadInput(BadRequest):
    """A callback's input is not what the explorer's own pages send (a hand-made or tampered request)."""


def log(line: str) -> None:
    """One line on stderr per refused or failed request (the terminal keeps the URL in view)."""
    print(f"planbench explore: {' '.join(line.split())[:300]}", file=sys.stderr, flush=True)


def _dotted(path: str) -> bool:
    for _ in range(3):  # %252e%252e decodes to %2e%2e, then to ..
        segs = path.replace("\\", "/").split("/")
        if any(s in (".", "..") for s in segs):
            return True
        decoded = unquote(path)
        if decoded == path:
            return False
        path = decoded
    return True


class Guard:
    """WSGI middleware in front of the Dash (Flask) server: refuses dot-segment paths before any route sees them."""

    def __init__(self, app: Callable) -> None:
        self.app = app

    def __call__(self, environ: dict, start_response: Callable) -> Any:
        raw = environ.get("REQUEST_URI") or environ.get("RAW_URI") or ""
        path = environ.get("PATH_INFO", "")
        if _dotted(path) or _dotted(raw.split("?", 1)[0]):
            log(f"404 {environ.get('REQUEST_METHOD', 'GET')} {raw or path}: refused (a path with '..' or '.')")
            return NotFound()(environ, start_response)
        return self.app(environ, start_response)


def install(server) -> None:
    """Guard a Flask server: dot-segment paths refused, every error one line (a 4xx as itself, anything else 500)."""
    from dash.exceptions import DependencyException
    from flask import request

    server.wsgi_app = Guard(server.wsgi_app)

    @server.errorhandler(Exception)
    def _one_line(exc: Exception):
        if isinstance(exc, HTTPException):
            if exc.code and exc.code >= 400:
                log(f"{exc.code} {request.method} {request.path}: {exc.description or exc.name}")
            return exc
        if isinstance(exc, DependencyException):  # a script Dash does not serve: nothing there
            log(f"404 {request.method} {request.path}: no such file")
            return "not found", 404
        log(f"500 {request.method} {request.path}: {type(exc).__name__}: {exc}")
        return "internal error (see the explorer's terminal)", 500
