"""The live page in a real headless browser: W pressed in the page that `walk --meshcat --teleop` prints drives the
robot forward.

The browser is Chromium driven over its DevTools protocol on a pipe (`--remote-debugging-pipe`: JSON messages
separated by NUL bytes on file descriptors 3 and 4), so no client library is needed. The key goes through the
browser's own input path (`Input.dispatchKeyEvent`), as a typed key would.
"""

import re
import subprocess
import sys
import time

import pytest

from tests.browser import BROWSER, DevTools


@pytest.mark.slow
@pytest.mark.skipif(BROWSER is None, reason="no Chromium on this machine (apt-get install chromium; .ci/run does)")
def test_pressing_w_in_the_live_page_walks_the_robot_forward(tmp_path):
    walk = subprocess.Popen(
        [sys.executable, "-m", "hexdrake.walk", "--meshcat", "--teleop", "--terrain", "flat", "--seconds", "14"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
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
        session = browser.open_page(url)
        # Wait until the page has made its controls (the teleop buttons arrive over the websocket).
        for _ in range(120):
            found = browser.evaluate(session, "document.body ? document.body.innerText : ''") or ""
            if "forward" in found:
                break
            time.sleep(0.25)
        else:
            pytest.fail("the page never showed the teleoperation buttons")
        for kind in ("keyDown", "keyUp"):
            browser.call(
                "Input.dispatchKeyEvent",
                session=session,
                type=kind,
                key="w",
                code="KeyW",
                windowsVirtualKeyCode=87,
                nativeVirtualKeyCode=87,
                text="w" if kind == "keyDown" else "",
            )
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
