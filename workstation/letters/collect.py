"""The paper's demonstration applet (§5.1, Fig. 6) as a local web page.

``klfd letters collect --out DIR`` serves, on 127.0.0.1 only, a page with a
canvas showing a letter's template. A click on the canvas makes a keyframe,
a drag a trajectory segment; "Save" sends the demonstration with its
declared type (TD, KD or HD) to the server, which checks it and writes it
into DIR (:mod:`klfd.letters.demo_files`). ``klfd letters --source DIR``
then learns from it. After each save the server also relearns that letter
and type from its demonstrations in memory (:mod:`workstation.letters.live_learning`:
KLfD at once, GMM+GMR for TD in the background) and the page draws the
reproductions with their cost against the skeleton.

Routes::

    GET  /                      the page (collect_page.html, package data)
    GET  /api/info              letters, types, canvas size, files saved so far
    GET  /template/<L>.png      the template image of letter L
    POST /api/demonstrations    a demonstration document -> 200 {"saved": name, "learned": {...}}
                                or 400 {"error": message}
    GET  /api/learned?letter=L&type=T   what the cell's demonstrations teach (LiveLetters.result)

The server is ``http.server.ThreadingHTTPServer`` from the standard library.
"""

from __future__ import annotations

import io
import json
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from pathlib import Path

from klfd.errors import UserError
from klfd.letters import INPUT_TYPES, LETTERS
from klfd.letters.geometry import CANVAS_HEIGHT, CANVAS_WIDTH
from recorder.daemon.loopback import LOOPBACK
from workstation.page_security import header_refusal

HOST = LOOPBACK
MAX_BODY_BYTES = 5_000_000
"""Largest demonstration accepted (about 100 000 pointer samples)."""


def page_html() -> bytes:
    """The collection page shipped with the package."""
    return resources.files("workstation.letters").joinpath("collect_page.html").read_bytes()


def template_png(letter: str) -> bytes:
    """PNG bytes of the template image of ``letter``."""
    from matplotlib.image import imsave

    from klfd.letters.geometry import template_image

    buffer = io.BytesIO()
    imsave(buffer, template_image(letter), format="png")
    return buffer.getvalue()


class CollectionServer(ThreadingHTTPServer):
    """The HTTP server; ``out_dir`` is where demonstrations are saved and
    ``log`` receives one line per saved or rejected demonstration."""

    daemon_threads = True

    def __init__(self, out_dir, port: int = 0, log=None) -> None:
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.log = log or (lambda line: None)
        self._templates: dict[str, bytes] = {}
        self._save_lock = threading.Lock()
        super().__init__((HOST, port), _Handler)
        self.live = _live_letters(self.out_dir, self.log)
        threading.Thread(target=self.live.warm_up, name="klfd-letters-warm-up", daemon=True).start()

    @property
    def url(self) -> str:
        return f"http://{HOST}:{self.server_address[1]}/"

    def template(self, letter: str) -> bytes:
        if letter not in self._templates:
            self._templates[letter] = template_png(letter)
        return self._templates[letter]

    def saved_counts(self) -> dict[str, dict[str, int]]:
        return {
            letter: {kind: len(list(self.out_dir.glob(f"{letter}_{kind}_*.json"))) for kind in INPUT_TYPES}
            for letter in LETTERS
        }

    def save(self, document) -> tuple[Path, dict]:
        """Save a document; returns its path and what its cell now teaches."""
        from klfd.letters.demo_files import document_to_demonstration, save_document

        with self._save_lock:  # numbering stays unique across request threads
            path = save_document(self.out_dir, document)
        letter, kind, demo = document_to_demonstration(document, path.name)
        learned = self.live.add(letter, kind, demo)
        if learned["gmm_gmr"] == "pending":
            threading.Thread(target=self.live.fit_baseline, args=(letter, kind), daemon=True).start()
        return path, learned


def _live_letters(out_dir: Path, log):
    """A ``LiveLetters`` holding the demonstrations already in ``out_dir``."""
    from klfd.letters.demo_files import read_directory
    from workstation.letters.live_learning import LiveLetters

    cells, problems = read_directory(out_dir)
    for problem in problems:
        log(f"not learned live: {problem}")
    return LiveLetters({key: [demo for _, demo in entries] for key, entries in cells.items()})


class _Handler(BaseHTTPRequestHandler):
    server: CollectionServer

    def log_message(self, format, *args) -> None:  # noqa: A002 - the base class's name
        pass

    def _send(self, status: int, body: bytes, content_type: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def _json(self, status: int, value) -> None:
        self._send(status, json.dumps(value).encode(), "application/json")

    def _refused(self) -> bool:
        """Answer 403 to a request from another site (workstation/page_security.py)."""
        reason = header_refusal(self.headers.get_all, self.server.server_address[1], websocket=False)
        if reason is not None:
            self.server.log(reason)
            self._json(HTTPStatus.FORBIDDEN, {"error": reason})
        return reason is not None

    def do_GET(self) -> None:  # noqa: N802 - http.server's name
        if self._refused():
            return
        path = self.path.split("?", 1)[0]
        if path in ("/", "/index.html"):
            self._send(HTTPStatus.OK, page_html(), "text/html; charset=utf-8")
        elif path == "/api/info":
            self._json(HTTPStatus.OK, {
                "letters": list(LETTERS),
                "types": list(INPUT_TYPES),
                "canvas": {"width": CANVAS_WIDTH, "height": CANVAS_HEIGHT},
                "saved": self.server.saved_counts(),
                "out_dir": str(self.server.out_dir),
            })
        elif path == "/api/learned":
            from urllib.parse import parse_qs, urlsplit

            query = parse_qs(urlsplit(self.path).query)
            letter, kind = query.get("letter", [""])[0], query.get("type", [""])[0]
            self._json(HTTPStatus.OK, {"learned": self.server.live.result(letter, kind)})
        elif path.startswith("/template/") and path.endswith(".png") and path[10:-4] in LETTERS:
            self._send(HTTPStatus.OK, self.server.template(path[10:-4]), "image/png")
        else:
            self._json(HTTPStatus.NOT_FOUND, {"error": f"no such page {path}"})

    def do_POST(self) -> None:  # noqa: N802
        if self._refused():
            return
        if self.path != "/api/demonstrations":
            self._json(HTTPStatus.NOT_FOUND, {"error": f"no such endpoint {self.path}"})
            return
        length = int(self.headers.get("Content-Length") or 0)
        if not 0 < length <= MAX_BODY_BYTES:
            self._json(HTTPStatus.BAD_REQUEST, {"error": f"expected a JSON body of 1 to {MAX_BODY_BYTES} bytes"})
            return
        try:
            document = json.loads(self.rfile.read(length))
            path, learned = self.server.save(document)
        except (UserError, ValueError) as error:
            self.server.log(f"rejected: {error}")
            self._json(HTTPStatus.BAD_REQUEST, {"error": str(error)})
            return
        self.server.log(f"saved {path}")
        self._json(HTTPStatus.OK, {"saved": path.name, "learned": learned})


def serve(out_dir, port: int = 8765, log=None) -> None:
    """Serve the page until interrupted (Ctrl-C); ``log`` defaults to
    printing each line at once."""
    log = log or (lambda line: print(line, flush=True))
    with CollectionServer(out_dir, port, log) as server:
        log(f"collecting demonstrations into {server.out_dir}; open {server.url} (Ctrl-C to stop)")
        server.serve_forever()
