"""The live page in a real headless browser: W pressed in the page that `walk --meshcat --teleop` prints drives the
robot forward.

The browser is Chromium driven over its DevTools protocol on a pipe (`--remote-debugging-pipe`: JSON messages
separated by NUL bytes on file descriptors 3 and 4), so no client library is needed. The key goes through the
browser's own input path (`Input.dispatchKeyEvent`), as a typed key would.
"""

import json
import os
import re
import subprocess
import sys
import time

import pytest

from tests.test_browser import BROWSER


class DevTools:
    """A minimal DevTools-protocol client on Chromium's pipe."""

    def __init__(self, profile: str):
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()
        os.set_inheritable(to_browser_r, True)
        os.set_inheritable(from_browser_w, True)
        command = [BROWSER, "--headless=new", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
                   "--enable-unsafe-swiftshader", "--disable-dev-shm-usage", "--no-first-run", "--disable-extensions",
                   f"--user-data-dir={profile}", "--window-size=960,540", "--remote-debugging-pipe", "about:blank"]

        def pipes_as_3_and_4() -> None:
            os.dup2(to_browser_r, 3)
            os.dup2(from_browser_w, 4)

        self.process = subprocess.Popen(command, preexec_fn=pipes_as_3_and_4, close_fds=False,
                                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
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


@pytest.mark.slow
@pytest.mark.skipif(BROWSER is None, reason="no Chromium on this machine (apt-get install chromium; .ci/run does)")
def test_pressing_w_in_the_live_page_walks_the_robot_forward(tmp_path):
    walk = subprocess.Popen([sys.executable, "-m", "hexdrake.walk", "--meshcat", "--teleop", "--terrain", "flat",
                             "--seconds", "14"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    browser = None
    try:
        url = None
        deadline = time.monotonic() + 120
        while url is None and time.monotonic() < deadline:
            line = walk.stderr.readline()
            assert line, "walk --meshcat --teleop ended before printing its URL"
            found = re.search(r"Meshcat: (http://\S+)", line)
            url = found.group(1) if found else None
        assert url is not None and re.match(r"http://(localhost|127\.0\.0\.1):\d+", url)
        browser = DevTools(str(tmp_path / "profile"))
        target = browser.call("Target.createTarget", url=url)["targetId"]
        session = browser.call("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        browser.call("Runtime.enable", session=session)
        # Wait until the page has made its controls (the teleop buttons arrive over the websocket).
        for _ in range(120):
            found = browser.call("Runtime.evaluate", session=session,
                                 expression="document.body ? document.body.innerText : ''")["result"].get("value", "")
            if "forward" in found:
                break
            time.sleep(0.25)
        else:
            pytest.fail("the page never showed the teleoperation buttons")
        for kind in ("keyDown", "keyUp"):
            browser.call("Input.dispatchKeyEvent", session=session, type=kind, key="w", code="KeyW",
                         windowsVirtualKeyCode=87, nativeVirtualKeyCode=87, text="w" if kind == "keyDown" else "")
        out, err = walk.communicate(timeout=180)
    finally:
        if browser is not None:
            browser.close()
        if walk.poll() is None:
            walk.kill()
    assert walk.returncode == 0, err[-2000:]
    summary = re.search(r"moved \(([-+.\d]+), ([-+.\d]+)\) m.*commands (.*)", out)
    assert summary, out
    assert "forward" in summary.group(3), out
    assert float(summary.group(1)) > 0.1, out  # walked forward after W
