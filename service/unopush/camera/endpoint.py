"""The camera endpoint: one capture thread reads the source, stamps and publishes each frame;
Zenoh callbacks only answer the info and status queryables from ready-made bytes.

Keys (docs/protocol.md): ``camera/<cam>/image`` (raw pixels, ``ImageHeader`` attachment, congestion
control DROP), ``camera/<cam>/info`` (``CameraInfo``, put at 1 Hz and queryable), ``status/camera``
(``ComponentStatus``, 1 Hz and queryable) and the liveliness token ``alive/camera``."""

from __future__ import annotations

import logging
import os
import threading
import time
from dataclasses import dataclass, replace

import zenoh

from unopush import __version__ as VERSION  # one version for every process
from unopush.camera.frames import CaptureError, Encoding, Frame, FrameSource, to_encoding
from unopush.endpoint.presence import ComponentPresence
from unopush.errors import ConfigError
from unopush.protocol import JSON_ENCODING, CameraInfo, ComponentStatus, ImageHeader, Keys
from unopush.transport.session import ZenohConfig, open_session

log = logging.getLogger(__name__)

STATUS_PERIOD_S = 1.0      # wall: status heartbeat and camera info
RETRY_PERIOD_S = 0.5       # wall: after a failed capture
REPLAY_WAIT_S = 2.0        # wall: longest wait of a replay for its first subscriber
LINGER_S = 0.3             # wall: at the end of a replay, so its last frame leaves before the session closes
COMPONENT = "camera"


@dataclass(frozen=True)
class CameraSettings:
    camera: str = "top"
    prefix: str = "uno/panda"
    encoding: Encoding = "mono8"
    rate_hz: float | None = None   # pacing of replays (None: the file's rate, else as fast as possible)


class CameraEndpoint:
    def __init__(self, settings: CameraSettings, source: FrameSource, zenoh_config: ZenohConfig,
                 info: CameraInfo | None, info_reason: str = ""):
        self.settings, self.source, self.zenoh_config = settings, source, zenoh_config
        self.keys = Keys(settings.prefix)
        self.info, self.info_reason = info, info_reason or ("ok" if info is not None else "no camera info")
        self.started = time.monotonic()
        self.state = "starting"
        self.reason = ""
        self.counters = {"frames": 0, "capture_errors": 0, "size_mismatch": 0}
        # every key present from the start: status() copies these dicts from Zenoh's threads
        self.timing = {"capture_ms": 0.0, "publish_ms": 0.0, "capture_to_publish_ms": 0.0}
        self.thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._seq = 0
        self._first: Frame | None = None
        self._entities: list = []

    # -- lifecycle --------------------------------------------------------------------------------

    def start(self) -> None:
        """Open the source (its first frame is checked against the info), then Zenoh, then capture."""
        self.source.open()
        try:
            self._first = self._read_first()
            self.session = open_session(self.zenoh_config)
        except BaseException:
            self.source.close()  # the device is free again before the process reports the error
            raise
        k, s, cam = self.keys, self.session, self.settings.camera
        self.pub_image = s.declare_publisher(k.camera_image(cam), congestion_control=zenoh.CongestionControl.DROP)
        self.pub_info = s.declare_publisher(k.camera_info(cam), encoding=JSON_ENCODING)
        # fresh status on query, not the last heartbeat's: the counters only grow and are copied whole
        self.presence = ComponentPresence(k, COMPONENT, lambda: self.status().to_bytes(), JSON_ENCODING)
        self._entities = [s.declare_queryable(k.camera_info(cam), self._on_info_query), *self.presence.declare(s)]
        self.state = "running"
        self._heartbeat()
        self.thread = threading.Thread(target=self._capture_main, name="capture", daemon=True)
        self.thread.start()
        self._entities.append(self.presence.declare_alive(s))

    def _read_first(self) -> Frame:
        frame = self.source.read()
        if frame is None:
            raise ConfigError(f"{self.source.name} has no frames")
        info = self.info
        if info is not None and (frame.width, frame.height) != (info.width, info.height):
            raise ConfigError(f"{self.source.name} gives {frame.width}x{frame.height} px frames, the intrinsics are "
                              f"for {info.width}x{info.height}")
        return frame

    def stop(self) -> None:
        self._stop.set()
        if self.thread is not None:
            self.thread.join(5)
        self.source.close()
        for entity in reversed(self._entities):
            try:
                entity.undeclare()
            except Exception:  # noqa: BLE001 - already gone with the session
                pass
        try:
            self.session.close()
        except Exception:  # noqa: BLE001 - closing at shutdown
            pass

    # -- Zenoh callbacks (no I/O but the reply) -----------------------------------------------------

    def _on_info_query(self, query: zenoh.Query) -> None:
        if self.info is not None:
            query.reply(query.key_expr, self.info.to_bytes(), encoding=JSON_ENCODING)

    # -- the capture thread -----------------------------------------------------------------------

    def _capture_main(self) -> None:
        period = self._period_s()
        next_status = time.monotonic() + STATUS_PERIOD_S
        frame, self._first = self._first, None
        if self.source.paced:
            self._wait_for_subscriber()
        next_frame = time.monotonic() - period  # the first frame at once
        while not self._stop.is_set():
            if time.monotonic() >= next_status:
                next_status = time.monotonic() + STATUS_PERIOD_S
                self._heartbeat()
            if frame is None:
                frame = self._capture()
                if frame is None and self.state == "ended":
                    self._stop.wait(LINGER_S)
                    break
                if frame is None:
                    continue
            if period > 0:  # a replay: its frame is "captured" when its slot comes
                next_frame = max(next_frame + period, time.monotonic())  # no burst after a stall
                self._stop.wait(max(0.0, next_frame - time.monotonic()))
                frame = replace(frame, stamp_s=time.time())
            self._publish(frame)
            frame = None
        self._heartbeat()

    def _wait_for_subscriber(self) -> None:
        """A replay starts once a subscriber is known (or after REPLAY_WAIT_S), so that its first
        frames are not put before the router has told this new session who listens."""
        deadline = time.monotonic() + REPLAY_WAIT_S
        while not self.pub_image.matching_status.matching and time.monotonic() < deadline:
            if self._stop.wait(0.01):
                return

    def _period_s(self) -> float:
        if not self.source.paced:
            return 0.0  # a live source delivers at its own rate
        rate = self.settings.rate_hz if self.settings.rate_hz is not None else self.source.rate_hz
        return 1.0 / rate if rate else 0.0

    def _capture(self) -> Frame | None:
        t = time.perf_counter()
        try:
            frame = self.source.read()
        except Exception as exc:  # noqa: BLE001 - a device hiccup (CaptureError, cv2.error) is retried, never fatal
            self.counters["capture_errors"] += 1
            known = isinstance(exc, CaptureError | ConfigError)
            self.state, self.reason = "fault", str(exc) if known else f"{type(exc).__name__}: {exc}"
            log.warning("capture failed: %s", self.reason)
            self._stop.wait(RETRY_PERIOD_S)
            return None
        if frame is None:
            self.state, self.reason = "ended", f"the replay of {self.source.name} ended"
            return None
        self.timing["capture_ms"] = (time.perf_counter() - t) * 1000
        self.state, self.reason = "running", ""
        return frame

    def _publish(self, frame: Frame) -> None:
        info = self.info
        if info is not None and (frame.width, frame.height) != (info.width, info.height):
            self.counters["size_mismatch"] += 1
            return
        t = time.perf_counter()
        pixels = to_encoding(frame, self.settings.encoding)
        height, width = pixels.shape[:2]
        header = ImageHeader(camera=self.settings.camera, seq=self._seq, stamp_s=frame.stamp_s,
                             publish_wall_s=time.time(), width=width, height=height,
                             encoding=self.settings.encoding, step=pixels.strides[0])
        self.pub_image.put(pixels.tobytes(), attachment=header.to_bytes())
        self._seq += 1
        self.counters["frames"] += 1
        self.timing["publish_ms"] = (time.perf_counter() - t) * 1000
        self.timing["capture_to_publish_ms"] = (header.publish_wall_s - frame.stamp_s) * 1000

    # -- status -----------------------------------------------------------------------------------

    def status(self) -> ComponentStatus:
        s = self.settings
        return ComponentStatus(component=COMPONENT, state=self.state, version=VERSION, pid=os.getpid(),
                               uptime_s=time.monotonic() - self.started, counters=dict(self.counters),
                               timing=dict(self.timing),
                               detail={"camera": s.camera, "source": self.source.name, "encoding": s.encoding,
                                       "camera_info": self.info_reason, "reason": self.reason})

    def _heartbeat(self) -> None:
        self.presence.publish(self.status().to_bytes())
        if self.info is not None:
            self.pub_info.put(self.info.to_bytes())
