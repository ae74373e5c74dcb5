"""Who may talk to a loopback page's server: the teaching station's page
drives the robot and the letters page writes demonstrations, so only the
server's own page may.

- The server listens on a loopback address only (``recorder.daemon.socket_server.loopback_host``).
- Every HTTP request and WebSocket handshake must carry ``Host`` equal to
  the server's own address (``127.0.0.1:PORT`` or ``localhost:PORT``): a
  page on another site that rebinds its name to 127.0.0.1 sends its own
  name and is refused.
- A WebSocket handshake must carry ``Origin`` equal to the server's page
  (``http://127.0.0.1:PORT`` or ``http://localhost:PORT``); an HTTP request
  with another ``Origin`` is refused too. Browsers always send ``Origin`` on
  WebSocket handshakes and cross-site requests, and a page cannot forge it.
- Each of ``Host`` and ``Origin`` appears at most once: a request with
  two is refused (which one a server reads would decide who gets in).
- The page may not be framed by another site (``frame-ancestors 'none'``).
"""

from __future__ import annotations

#: The loopback names a page's server answers to (the address and the name): two *sites* to a browser, so
#: a page on one can frame a view from the other in its own renderer process (``workstation.viewer_proxy``).
LOOPBACK_NAMES = ("127.0.0.1", "localhost")


def own_hosts(port: int) -> set[str]:
    """``Host`` header values of the server's own address."""
    return {f"{name}:{port}" for name in LOOPBACK_NAMES}


def other_loopback_name(host: str | None) -> str:
    """The loopback name that is not the one in ``host`` (a ``Host`` header
    value, ``NAME:PORT``): the other site for a frame; ``localhost`` for
    anything but a ``localhost`` host."""
    name = (host or "").rsplit(":", 1)[0]
    return LOOPBACK_NAMES[0] if name == LOOPBACK_NAMES[1] else LOOPBACK_NAMES[1]


def own_origins(port: int) -> set[str]:
    """``Origin`` header values of the server's own page."""
    return {f"http://{host}" for host in own_hosts(port)}


def refusal(host: str | None, origin: str | None, port: int, websocket: bool) -> str | None:
    """Why a request with these headers is refused, or None to accept it."""
    if host not in own_hosts(port):
        return f"refused: Host {host!r} is not this page's address (127.0.0.1:{port})"
    if origin is None:
        return "refused: a WebSocket needs this page's Origin" if websocket else None
    if origin not in own_origins(port):
        return f"refused: Origin {origin!r} is not this page's (http://127.0.0.1:{port})"
    return None


def header_refusal(get_all, port: int, websocket: bool) -> str | None:
    """:func:`refusal` for a request whose headers ``get_all(name)`` gives
    (every value of ``name``: a list, or None when absent); a request with
    two ``Host`` or two ``Origin`` headers is refused."""
    values = {}
    for name in ("Host", "Origin"):
        found = list(get_all(name) or [])
        if len(found) > 1:
            return f"refused: {len(found)} {name} headers; expected one"
        values[name] = found[0] if found else None
    return refusal(values["Host"], values["Origin"], port, websocket)
