"""A recorded replay opened in a real headless browser shows the robot where the camera frames it."""

import shutil
import subprocess

import numpy as np
import pytest

from hexdrake.simulation.diagram import WalkConfig
from hexdrake.simulation.replay import record_episode

BROWSER = next((shutil.which(b) for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)), None)


@pytest.mark.slow
@pytest.mark.skipif(BROWSER is None, reason="no Chromium on this machine (apt-get install chromium; .ci/run does)")
def test_a_replay_opens_with_the_robot_framed_in_the_middle(tmp_path):
    import matplotlib.image

    html = record_episode(WalkConfig(terrain="flat", seconds=2.0), np.zeros(0), tmp_path / "replay.html")
    png = tmp_path / "shot.png"
    for attempt in range(2):  # a browser start can stall on a loaded machine; one retry with a fresh profile
        command = [BROWSER, "--headless=new", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
                   "--enable-unsafe-swiftshader", "--disable-dev-shm-usage", "--no-first-run", "--disable-extensions",
                   f"--user-data-dir={tmp_path / f'profile{attempt}'}", "--window-size=960,540",
                   "--virtual-time-budget=4000", f"--screenshot={png}", html.as_uri()]
        try:
            run = subprocess.run(command, capture_output=True, text=True, timeout=120)
            break
        except subprocess.TimeoutExpired:
            pass
    else:
        pytest.fail("the headless browser did not finish a screenshot in 2 x 120 s")
    assert png.is_file(), run.stderr[-2000:]
    image = matplotlib.image.imread(png)[..., :3]
    h, w = image.shape[:2]
    # The torso is blue (its visual colour); the camera looks at it, so it is in the middle of the view.
    blue = (image[..., 2] > image[..., 0] + 0.15) & (image[..., 2] > image[..., 1] + 0.05)
    middle = blue[int(0.3 * h):int(0.7 * h), int(0.3 * w):int(0.7 * w)]
    assert middle.mean() > 0.02, f"robot pixels in the middle: {middle.mean():.4f}"
    border = np.concatenate([blue[: h // 10].ravel(), blue[-h // 10:].ravel(), blue[:, : w // 10].ravel()])
    assert border.mean() < 0.01  # background and terrain around it
