"""The recording in the real Rerun Viewer (native, software Vulkan under Xvfb), through the
project's own screenshot script, docs/viewer-shots.sh: what a user opens."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
NEEDS = ("Xvfb", "xdotool", "import")


@pytest.mark.skipif(any(shutil.which(tool) is None for tool in NEEDS),
                    reason="the viewer screenshots need Xvfb, xdotool and imagemagick (Debian: xvfb xdotool imagemagick "
                           "x11-utils mesa-vulkan-drivers libgl1-mesa-dri)")
def test_the_recording_opens_in_the_viewer_with_its_blueprint(tmp_path):
    import cv2

    rrd = tmp_path / "short.rrd"
    run = subprocess.run([sys.executable, "-m", "dora_bt.cli", "run", "--time-limit", "12", "--record", str(rrd)],
                         capture_output=True, text=True, timeout=300)
    assert rrd.is_file(), run.stderr
    env = {"PATH": f"{Path(sys.executable).parent}:/usr/bin:/bin"}
    shots = subprocess.run(["bash", str(ROOT / "docs" / "viewer-shots.sh"), str(rrd), str(tmp_path / "shots"), "1.0"],
                           capture_output=True, text=True, timeout=240, env=env)
    assert shots.returncode == 0, shots.stderr[-2000:]
    image = cv2.imread(str(tmp_path / "shots" / "at-1.0.png"))
    assert image is not None and image.shape[:2] == (1000, 1600)
    assert image.std() > 20  # a picture, not a black window
    b, g, r = (image[..., k].astype(int) for k in range(3))
    green = np.mean((g > r + 40) & (g > b + 40))  # SUCCESS lanes and tree marks
    yellow = np.mean((r > g) & (g > b + 60) & (r > 140))  # RUNNING lanes (the mission is cut at 12 s)
    assert green > 0.005 and yellow > 0.005, (green, yellow)
