"""Headless Chromium for the browser tests, driven over its DevTools protocol on a pipe.

`--remote-debugging-pipe` carries JSON messages separated by NUL bytes on file descriptors 3 and 4, so no client
library is needed, and every call has its own timeout: a browser that stalls on a loaded machine fails a call in
seconds instead of hanging a whole `--screenshot` run.
"""

import base64
import json
import os
import shutil
import subprocess
import time

BROWSER = next((shutil.which(b) for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)), None)


class DevTools:
    """A minimal DevTools-protocol client on Chromium's pipe."""

    def __init__(self, profile: str):
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()
        os.set_inheritable(to_browser_r, True)
        os.set_inheritable(from_browser_w, True)
        command = [
            BROWSER,
            "--headless=new",
            "--no-sandbox",
            "--disable-gpu",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--disable-dev-shm-usage",
            "--no-first-run",
            "--disable-extensions",
            f"--user-data-dir={profile}",
            "--window-size=960,540",
            "--remote-debugging-pipe",
            "about:blank",
        ]

        def pipes_as_3_and_4() -> None:
            os.dup2(to_browser_r, 3)
            os.dup2(from_browser_w, 4)

        self.process = subprocess.Popen(
            command, preexec_fn=pipes_as_3_and_4, close_fds=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        os.close(to_browser_r)
        os.close(from_browser_w)
        self._buffer = b""
        self._next_id = 0

    def call(self, method: str, session: str | None = None, timeout: float = 30.0, **params) -> dict:
        self._next_id += 1
        message: dict = {"id": self._next_id, "method": method, "params": params}
        if session is not None:
            message["sessionId"] = session
        os.write(self._to_browser, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            while b"\0" in self._buffer:
                raw, self._buffer = self._buffer.split(b"\0", 1)
                reply = json.loads(raw)
                if reply.get("id") == self._next_id:
                    if "error" in reply:
                        raise RuntimeError(f"{method}: {reply['error']}")
                    return reply.get("result", {})
            chunk = os.read(self._from_browser, 65536)
            if not chunk:
                raise RuntimeError("the browser closed its pipe")
            self._buffer += chunk
        raise TimeoutError(f"{method}: no answer in {timeout} s")

    def close(self) -> None:
        self.process.kill()
        self.process.wait(timeout=10)
        os.close(self._to_browser)
        os.close(self._from_browser)

    def open_page(self, url: str) -> str:
        """A new tab on `url`; returns its session id (flattened)."""
        target = self.call("Target.createTarget", url=url)["targetId"]
        session = self.call("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        self.call("Runtime.enable", session=session)
        return session

    def evaluate(self, session: str, expression: str):
        return self.call("Runtime.evaluate", session=session, expression=expression)["result"].get("value")

    def screenshot(self, session: str) -> bytes:
        """The tab's viewport as PNG bytes."""
        return base64.b64decode(self.call("Page.captureScreenshot", session=session, format="png", timeout=60)["data"])
