"""Headless Chromium driven over the DevTools protocol on a pipe (``--remote-debugging-pipe``):
no port, no websocket library. Messages are JSON objects terminated by a NUL byte; Chromium
reads commands on its fd 3 and writes replies and events on its fd 4.

Used by the browser tests to read the three.js scene of an exported Meshcat page while it plays.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
SKIP_REASON = ("Chromium is not installed (.ci/run installs the Debian package chromium); "
               "cannot render the exported HTML")

FLAGS = ["--headless", "--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader",
         "--disable-gpu", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", "--no-first-run", "--mute-audio",
         # keep animating although nothing is visible on a real screen
         "--disable-background-timer-throttling", "--disable-renderer-backgrounding",
         "--disable-backgrounding-occluded-windows"]


class BrowserError(RuntimeError):
    """Chromium did not answer as expected."""


class Chromium:
    """One headless Chromium; :meth:`open` a page, :meth:`evaluate` JavaScript in it.

    Every wait is a condition with a generous deadline (a loaded machine is slow), never a
    fixed sleep that the result depends on.
    """

    def __init__(self, width: int = 1280, height: int = 800, timeout: float = 120.0) -> None:
        if CHROMIUM is None:
            raise BrowserError(SKIP_REASON)
        self.timeout = timeout
        self._profile = tempfile.TemporaryDirectory(prefix="mmrbd-chromium-")
        to_chrome_r, self._w = os.pipe()
        self._r, from_chrome_w = os.pipe()
        # the child's fd 3 reads our commands and its fd 4 writes the replies
        self.proc = subprocess.Popen(
            [CHROMIUM, *FLAGS, f"--user-data-dir={self._profile.name}",
             f"--window-size={width},{height}", "--remote-debugging-pipe", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            pass_fds=(3, 4), preexec_fn=_dup_fds(to_chrome_r, from_chrome_w),
        )
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self._buf = b""
        self._id = 0
        #: JavaScript run in every new document before the page's own scripts
        self.init_scripts: list[str] = []
        self.session = ""

    # -- protocol ---------------------------------------------------------------------------
    def _read_message(self, deadline: float) -> dict[str, Any]:
        import select

        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0:
                raise BrowserError("Chromium did not answer in time")
            ready, _, _ = select.select([self._r], [], [], min(left, 1.0))
            if ready:
                chunk = os.read(self._r, 1 << 20)
                if not chunk:
                    raise BrowserError("Chromium closed the DevTools pipe")
                self._buf += chunk
        msg, self._buf = self._buf.split(b"\0", 1)
        return dict(json.loads(msg))

    def send(self, method: str, session: str | None = None, **params: Any) -> dict[str, Any]:
        """One DevTools command; returns its ``result`` (raises on a protocol error)."""
        self._id += 1
        msg: dict[str, Any] = {"id": self._id, "method": method, "params": params}
        sid = self.session if session is None else session
        if sid:
            msg["sessionId"] = sid
        os.write(self._w, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + self.timeout
        while True:
            reply = self._read_message(deadline)
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise BrowserError(f"{method}: {reply['error']}")
                return dict(reply.get("result", {}))

    # -- pages ------------------------------------------------------------------------------
    def open(self, path: Path, cpu_throttling: float = 1.0) -> None:
        """Open ``path`` in a new page and attach to it; ``cpu_throttling`` > 1 slows the
        page's CPU that many times (DevTools' emulation of a slow or loaded machine)."""
        target = self.send("Target.createTarget", session="", url="about:blank")["targetId"]
        self.session = self.send("Target.attachToTarget", session="", targetId=target,
                                 flatten=True)["sessionId"]
        self.send("Page.enable")
        for script in self.init_scripts:
            self.send("Page.addScriptToEvaluateOnNewDocument", source=script)
        if cpu_throttling != 1.0:
            self.send("Emulation.setCPUThrottlingRate", rate=cpu_throttling)
        self.send("Page.navigate", url=path.resolve().as_uri())

    def evaluate(self, expression: str) -> Any:
        """The JSON value of a JavaScript expression in the page (a promise is awaited)."""
        res = self.send("Runtime.evaluate", expression=expression, returnByValue=True,
                        awaitPromise=True)
        if "exceptionDetails" in res:
            raise BrowserError(f"JavaScript error: {res['exceptionDetails']}")
        return res["result"].get("value")

    def wait_for(self, expression: str, timeout: float | None = None) -> Any:
        """Evaluate ``expression`` until it is truthy; returns its value."""
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while True:
            try:
                value = self.evaluate(expression)
            except BrowserError:
                value = None  # the page may still be loading
            if value:
                return value
            if time.monotonic() > deadline:
                raise BrowserError(f"timed out waiting for {expression!r}")
            time.sleep(0.05)  # a poll interval, not a condition

    def screenshot(self, path: Path) -> Path:
        import base64

        data = self.send("Page.captureScreenshot", format="png")["data"]
        path.write_bytes(base64.b64decode(data))
        return path

    def close(self) -> None:
        try:
            self.send("Browser.close", session="")
        except (BrowserError, OSError):
            pass
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        for fd in (self._r, self._w):
            try:
                os.close(fd)
            except OSError:
                pass
        self._profile.cleanup()

    def __enter__(self) -> Chromium:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _dup_fds(read_end: int, write_end: int) -> Any:
    import fcntl

    def setup() -> None:  # runs in the child between fork and exec
        r, w = (fcntl.fcntl(fd, fcntl.F_DUPFD, 10) for fd in (read_end, write_end))
        os.dup2(r, 3)
        os.dup2(w, 4)
    return setup
