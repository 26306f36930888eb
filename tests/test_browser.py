"""A recorded replay opened in a real headless browser shows the robot where the camera frames it."""

import io
import time

import numpy as np
import pytest

from hexdrake.simulation.diagram import WalkConfig
from hexdrake.simulation.replay import record_episode
from tests.browser import BROWSER, DevTools


def torso_pixels(png: bytes) -> tuple[float, float]:
    """Fractions of blue (torso-coloured) pixels in the middle of the view and along its border."""
    import matplotlib.image

    image = matplotlib.image.imread(io.BytesIO(png), format="png")[..., :3]
    h, w = image.shape[:2]
    blue = (image[..., 2] > image[..., 0] + 0.15) & (image[..., 2] > image[..., 1] + 0.05)
    middle = blue[int(0.3 * h) : int(0.7 * h), int(0.3 * w) : int(0.7 * w)]
    border = np.concatenate([blue[: h // 10].ravel(), blue[-h // 10 :].ravel(), blue[:, : w // 10].ravel()])
    return float(middle.mean()), float(border.mean())


@pytest.mark.slow
@pytest.mark.skipif(BROWSER is None, reason="no Chromium on this machine (apt-get install chromium; .ci/run does)")
def test_a_replay_opens_with_the_robot_framed_in_the_middle(tmp_path):
    html = record_episode(WalkConfig(terrain="flat", seconds=2.0), np.zeros(0), tmp_path / "replay.html")
    browser = DevTools(str(tmp_path / "profile"))
    try:
        session = browser.open_page(html.as_uri())
        # The page builds its scene from the recording in script; software WebGL on a loaded machine can take a
        # while to draw the first frame, so look again until the deadline rather than trusting one fixed wait.
        middle = border = 0.0
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if browser.evaluate(session, "document.querySelectorAll('canvas').length"):
                middle, border = torso_pixels(browser.screenshot(session))
                if middle > 0.02:
                    break
            time.sleep(1.0)
    finally:
        browser.close()
    # The torso is blue (its visual colour); the camera looks at it, so it is in the middle of the view.
    assert middle > 0.02, f"robot pixels in the middle: {middle:.4f}"
    assert border < 0.01, f"robot pixels along the border: {border:.4f}"  # background and terrain around it
