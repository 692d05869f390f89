"""Property-based fuzzing of the C++ sidecar's frame subscriber (``camera/<cam>/image``: a JSON
``ImageHeader`` attachment and raw pixels) against the real binary: every frame is counted, every bad
one is refused with a reason in its status, it keeps answering and still turns a good frame into a
pose afterwards. Skipped when the binary has not been built (make cpp)."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
import zenoh
from hypothesis import strategies as st
from unopush.bench.perception import BINARY, SynthCamera, apriltag_texture, image_header, render_tag, tags_file
from unopush.protocol import ComponentStatus, Keys, ObjectPose, decode
from unopush.transport.session import ZenohConfig, free_tcp_port, open_router, open_session

from tests.fuzz.conftest import PROFILES, fuzz
from tests.fuzz.strategies import RAW_BYTES, encode, mutated
from tests.support.processes import ManagedProcess

pytestmark = [pytest.mark.integration,
              pytest.mark.filterwarnings("ignore::hypothesis.errors.HypothesisWarning"),
              pytest.mark.skipif(not BINARY.exists(), reason=f"uno-perception not built at {BINARY} (make cpp)")]

CAM = SynthCamera()
COUNT_WAIT_S = 5.0


class Sidecar:
    """A router, the sidecar process and a client session publishing frames to it."""

    def __init__(self, tmp):
        endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
        self.keys = Keys(f"uno/fz{free_tcp_port()}")
        self.router = open_router(endpoint)
        self.session = open_session(ZenohConfig(connect=endpoint))
        info = json.dumps(CAM.info()).encode()
        self.info_q = self.session.declare_queryable(self.keys.camera_info("top"),
                                                     lambda query: query.reply(query.key_expr, info))
        self.proc = ManagedProcess([str(BINARY), "--connect", endpoint, "--prefix", self.keys.prefix, "--camera",
                                    "top", "--tags", str(tags_file(tmp / "tags.json"))],
                                   name="uno-perception", ready_timeout_s=30).start()
        self.pub = self.session.declare_publisher(self.keys.camera_image("top"),
                                                  congestion_control=zenoh.CongestionControl.BLOCK)
        try:
            self._wait_matching()
            self.frames = self._first_status()["counters"]["frames_in"]
        except BaseException:
            self.stop()  # never leave the sidecar behind
            raise

    def _wait_matching(self, timeout_s: float = 30.0) -> None:
        """Until the sidecar's subscriber matches the publisher: a frame put before that is lost."""
        deadline = time.monotonic() + timeout_s
        while not self.pub.matching_status.matching:
            assert time.monotonic() < deadline, "the sidecar's frame subscriber never matched"
            time.sleep(0.02)

    def _first_status(self, timeout_s: float = 30.0) -> dict:
        """The status once the sidecar answers it (a loaded machine may take a while after READY)."""
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                return self.status()
            except AssertionError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)

    def status(self) -> dict:
        replies = [r.ok.payload.to_bytes() for r in self.session.get(self.keys.status("perception"), timeout=2.0)
                   if r.ok is not None]
        assert len(replies) == 1, "the sidecar did not answer its status"
        return decode(ComponentStatus, replies[0]).to_dict()

    def put(self, pixels: bytes, attachment: bytes | None) -> dict:
        """Publish one frame; the status once the sidecar has counted it."""
        bad0 = self.status()["counters"]["bad_frames"]
        if attachment is None:
            self.pub.put(pixels)
        else:
            self.pub.put(pixels, attachment=attachment)
        self.frames += 1
        deadline = time.monotonic() + COUNT_WAIT_S
        st = self.status()
        while st["counters"]["frames_in"] < self.frames and time.monotonic() < deadline:
            time.sleep(0.01)
            st = self.status()
        assert st["counters"]["frames_in"] == self.frames, (st["counters"], attachment)
        st["bad_since"] = st["counters"]["bad_frames"] - bad0
        return st

    def stop(self) -> None:
        self.proc.stop()
        self.info_q.undeclare()
        self.session.close()
        self.router.close()


@pytest.fixture(scope="module")
def sidecar(tmp_path_factory):
    s = Sidecar(tmp_path_factory.mktemp("fzsidecar"))
    yield s
    s.stop()


def frames() -> st.SearchStrategy[tuple[bytes, bytes | None]]:
    """A mutated header of a small mono8 or rgb8 frame (or raw bytes, or none) with pixels of the
    header's size, a byte short or long, or none."""
    bases = st.sampled_from([image_header(1, 1.0, 32, 24), image_header(2, 2.0, 16, 8, "rgb8")])
    header = st.one_of(bases.flatmap(lambda h: mutated(h).map(encode)), RAW_BYTES, st.none())
    size = st.sampled_from([32 * 24, 16 * 8 * 3, 32 * 24 - 1, 16 * 8 * 3 + 1, 0, 1])
    return st.tuples(size.map(lambda n: bytes(n)), header)


def check_frame(sidecar: Sidecar, frame: tuple[bytes, bytes | None]) -> None:
    st = sidecar.put(*frame)
    assert st["bad_since"] in (0, 1), st["counters"]
    if st["bad_since"]:
        assert st["detail"]["last_bad_frame"].strip(), st["detail"]


@pytest.mark.parametrize("profile", PROFILES)
def test_fuzzed_frames_are_counted_refused_with_a_reason_and_survived(sidecar, profile):
    fuzz(frames(), lambda f: check_frame(sidecar, f), profile, 60)
    assert sidecar.proc.alive, sidecar.proc.output()[-3000:]
    poses: list[bytes] = []
    sub = sidecar.session.declare_subscriber(sidecar.keys.object_pose, lambda s: poses.append(s.payload.to_bytes()))
    try:
        img = render_tag(CAM, 0, 0.05, 0.01, 0.02, 0.03, 0.3, texture=apriltag_texture(0),
                         rng=np.random.default_rng(0))
        deadline = time.monotonic() + 10.0
        seq = 100
        while not poses and time.monotonic() < deadline:
            sidecar.pub.put(img.tobytes(), attachment=encode(image_header(seq, 10.0, CAM.width, CAM.height)))
            seq += 1
            time.sleep(0.2)
    finally:
        sub.undeclare()
    assert poses, "no pose from a good frame after the fuzzing"
    decode(ObjectPose, poses[0])
