"""The one place a frame source is chosen from the command line's choice."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from unopush.camera.frames import FrameSource

SourceKind = Literal["device", "video", "folder", "realsense"]


@dataclass(frozen=True)
class SourceSpec:
    kind: SourceKind
    target: str                       # device path or index, file, folder, RealSense serial ("" = first)
    width: int | None = None          # live sources: requested size
    height: int | None = None
    rate_hz: float | None = None      # live: requested rate; replays: playback rate (0: as fast as possible)
    exposure: float | None = None     # live: manual exposure in the driver's units
    loop: bool = False                # replays: start again at the end


def open_source(spec: SourceSpec) -> FrameSource:
    """The source for ``spec`` (not yet opened)."""
    if spec.kind == "device":
        from unopush.camera.device import DeviceSource

        return DeviceSource(spec.target, spec.width, spec.height, spec.rate_hz, spec.exposure)
    if spec.kind == "realsense":
        from unopush.camera.realsense import RealSenseSource

        return RealSenseSource(spec.target, spec.width, spec.height, spec.rate_hz, spec.exposure)
    from unopush.camera.replay import ImageFolderSource, VideoFileSource

    if spec.kind == "video":
        return VideoFileSource(spec.target, spec.loop)
    return ImageFolderSource(spec.target, spec.loop)
