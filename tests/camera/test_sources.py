"""Frame sources: image folder and video file replays, the encoding conversion, the source choice."""

from __future__ import annotations

import importlib.util

import cv2
import numpy as np
import pytest
from unopush.camera.frames import Frame, to_encoding
from unopush.camera.replay import ImageFolderSource, VideoFileSource
from unopush.camera.sources import SourceSpec, open_source
from unopush.errors import ConfigError


def write_folder(folder, count: int = 3) -> list[np.ndarray]:
    images = [np.full((24, 32), 40 * (n + 1), np.uint8) for n in range(count)]
    for n, img in enumerate(images):
        cv2.imwrite(str(folder / f"f{n:03d}.png"), img)
    (folder / "notes.txt").write_text("not an image")
    return images


def test_folder_plays_in_name_order_then_ends_or_loops(tmp_path):
    images = write_folder(tmp_path)
    once = ImageFolderSource(tmp_path)
    once.open()
    got = [once.read() for _ in range(4)]
    assert [f.pixels[0, 0] for f in got[:3]] == [img[0, 0] for img in images] and got[3] is None
    assert got[0].color == "gray" and got[0].stamp_s <= got[1].stamp_s and once.paced
    looped = ImageFolderSource(tmp_path, loop=True)
    looped.open()
    assert [looped.read().pixels[0, 0] for _ in range(5)] == [40, 80, 120, 40, 80]


def test_folder_without_images_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="no images"):
        ImageFolderSource(tmp_path).open()
    with pytest.raises(ConfigError, match="not found"):
        ImageFolderSource(tmp_path / "missing").open()


def test_video_file_has_its_rate_and_loops(tmp_path):
    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 12.0, (64, 48))
    for n in range(4):
        writer.write(np.full((48, 64, 3), 50 * n, np.uint8))
    writer.release()
    src = VideoFileSource(path, loop=True)
    src.open()
    frames = [src.read() for _ in range(6)]
    assert src.rate_hz == pytest.approx(12.0) and all(f is not None and f.color == "bgr" for f in frames)
    assert [f.width for f in frames] == [64] * 6 and frames[4].pixels.mean() == pytest.approx(0, abs=3)
    src.close()
    once = VideoFileSource(path)
    once.open()
    assert sum(1 for _ in iter(once.read, None)) == 4


def test_encodings():
    bgr = np.zeros((2, 3, 3), np.uint8)
    bgr[..., 2] = 255  # red in BGR order
    rgb8 = to_encoding(Frame(bgr, "bgr", 0.0), "rgb8")
    assert rgb8.shape == (2, 3, 3) and rgb8[0, 0].tolist() == [255, 0, 0] and rgb8.flags.c_contiguous
    mono = to_encoding(Frame(bgr, "bgr", 0.0), "mono8")
    assert mono.shape == (2, 3) and mono[0, 0] == 76  # 0.299 * 255
    gray = np.full((2, 3), 9, np.uint8)
    assert to_encoding(Frame(gray, "gray", 0.0), "rgb8")[1, 2].tolist() == [9, 9, 9]
    assert to_encoding(Frame(gray, "gray", 0.0), "mono8") is not None


def test_source_choice(tmp_path):
    assert isinstance(open_source(SourceSpec("folder", str(tmp_path))), ImageFolderSource)
    assert isinstance(open_source(SourceSpec("video", str(tmp_path / "a.mp4"))), VideoFileSource)
    device = open_source(SourceSpec("device", "7", width=640, height=480, rate_hz=30))
    assert device.name == "v4l2:7" and device.device == 7 and not device.paced


@pytest.mark.skipif(importlib.util.find_spec("pyrealsense2") is not None, reason="pyrealsense2 is installed")
def test_realsense_without_the_package_says_what_to_install():
    with pytest.raises(ConfigError, match="pip install pyrealsense2"):
        open_source(SourceSpec("realsense", "")).open()
