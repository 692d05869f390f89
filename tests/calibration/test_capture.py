"""calibrate capture: frames of a running `unopush camera` saved as PNG files, pixel for pixel."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from unopush.calibration.cli import main
from unopush.calibration.files import Intrinsics, write_intrinsics

from tests.support.processes import unopush

pytestmark = pytest.mark.integration


def test_capture_saves_the_served_frames(router_endpoint, keys, tmp_path, capsys):
    frames = tmp_path / "frames"
    frames.mkdir()
    rng = np.random.default_rng(0)
    originals = [rng.integers(0, 255, (48, 64, 3), dtype=np.uint8) for _ in range(3)]
    for n, img in enumerate(originals):
        cv2.imwrite(str(frames / f"{n}.png"), img)
    write_intrinsics(tmp_path / "c.yaml", Intrinsics(np.array([[50.0, 0, 31.5], [0, 50, 23.5], [0, 0, 1]]),
                                                     np.zeros(0), 64, 48))
    with unopush("camera", "-e", router_endpoint, "--prefix", keys.prefix, "--folder", str(frames), "--loop",
                 "--rate-hz", "20", "--encoding", "rgb8", "--intrinsics", str(tmp_path / "c.yaml"),
                 name="unopush camera", ready_timeout_s=30):
        assert main(["capture", "-e", router_endpoint, "--prefix", keys.prefix, "--count", "3", "--every-s", "0.1",
                     "--out", str(tmp_path / "saved"), "--timeout-s", "10"]) == 0, capsys.readouterr()
    saved = sorted((tmp_path / "saved").glob("top_*.png"))
    assert len(saved) == 3
    for path in saved:
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        assert any(np.array_equal(img, o) for o in originals), path  # rgb8 on the wire, BGR in the file


def test_capture_without_a_camera_times_out(router_endpoint, keys, tmp_path, capsys):
    assert main(["capture", "-e", router_endpoint, "--prefix", keys.prefix, "--out", str(tmp_path),
                 "--timeout-s", "0.5"]) == 2
    assert "0 of 1 frames" in capsys.readouterr().err
