"""The sim endpoint as a real process behind a real router (one shared lockstep process per module)."""

from __future__ import annotations

import json
import math
import subprocess
import time

import cv2
import numpy as np
import pytest
from unopush.protocol import CameraInfo, ComponentStatus, LeaseReply, SimResetReply, decode
from unopush_sim import spec as specs
from unopush_sim.config import REACH_WORKSPACE, CameraConfig

from tests.support.endpoint_client import EndpointTestClient
from tests.support.processes import BIN

pytestmark = pytest.mark.integration

PATH_ATOL_M = 0.001
SPEED_RTOL = 0.05
PIX_ATOL = 1.0


@pytest.fixture(scope="module")
def client(sim_proc, mod_router, mod_keys):
    c = EndpointTestClient(mod_router, mod_keys, client_id="tester")
    assert c.acquire().granted
    yield c
    c.close()


def _dist_to_polyline(p, pts):
    best = math.inf
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        a, b = np.asarray(a), np.asarray(b)
        t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0, 1)
        best = min(best, float(np.linalg.norm(p - (a + t * (b - a)))))
    return best


def test_status_describes_the_endpoint(client, mod_keys):
    st = decode(ComponentStatus, client.query(mod_keys.status("endpoint")))
    info = st.endpoint
    assert info.kind == "sim" and info.mode == "lockstep" and st.detail["object"] == "X"
    assert info.workspace.to_workspace() == REACH_WORKSPACE  # the polygon of the arm's reach
    assert (info.workspace.x, info.workspace.y) == ([-0.22, 0.25], [-0.30, 0.30])  # bounds for old readers
    assert info.push_height_m > 0 and info.pusher_radius_m > 0 and info.speed_limit_mps == 0.1
    assert info.tick_s == 0.05 and info.command_timeout_s == 30.0 and info.retract_m == 0.1  # as sim_proc starts it
    assert not {"workspace", "kind", "mode"} & set(st.detail)  # typed now, not in the free-form detail


def test_path_is_followed_within_1mm_at_speed(client):
    assert client.reset(object="X", pose=[0.12, 0.2, 0.0]).ok
    pts = [[-0.15, -0.1], [-0.05, -0.1], [-0.05, 0.0], [-0.12, 0.05]]
    speed = 0.08
    rep = client.command("path", pts, speed=speed)
    assert rep.accepted, rep.reason
    seq = rep.seq
    client.clear()
    done = client.wait_state(lambda s: s.command_seq == seq and s.status == "done", 60)
    assert np.linalg.norm(np.array(done.position[:2]) - pts[-1]) < PATH_ATOL_M
    with client.lock:
        states = [s for s in client.states if s.command_seq == seq]
    on_path = [s for s in states if abs(s.position[2] - 0.02) < 1e-4]
    assert len(on_path) > 50
    errs = [_dist_to_polyline(np.array(s.position[:2]), pts) for s in on_path]
    assert max(errs) < PATH_ATOL_M, max(errs)
    speeds = [np.linalg.norm(s.velocity[:2]) for s in on_path[len(on_path) // 4: len(on_path) // 2]]
    assert np.median(speeds) == pytest.approx(speed, rel=SPEED_RTOL)
    assert done.last_accepted_seq == seq and done.holder == "tester"


def _push(client, name):
    spec = specs.load_builtin(name)
    half = max(p.offset_m[0] + p.size_m[0] / 2 for p in spec.parts)
    assert client.reset(object=name, pose=[0.0, 0.0, 0.0]).ok
    t0 = client.truth()
    start = -(half + 0.03)
    rep = client.command("path", [[start, 0.005], [start + 0.1, 0.005]], speed=0.1)
    assert rep.accepted, rep.reason
    client.wait_state(lambda s: s.command_seq == rep.seq and s.status == "done", 60)
    time.sleep(0.3)
    return t0, client.truth()


@pytest.mark.parametrize("name", specs.builtin_names())
def test_push_moves_each_builtin_object_and_truth_follows(client, name):
    t0, t1 = _push(client, name)
    assert t1.object == name
    assert t1.x - t0.x > 0.03, (t0, t1)
    assert t1.stamp_s > t0.stamp_s
    with client.lock:
        xs = [t.x for t in client.truths if t.object == name]
    assert xs and max(xs) - min(xs) > 0.03


def test_refusals_move_nothing(client, mod_router, mod_keys):
    assert client.reset(object="X", pose=[0.1, 0.0, 0.0]).ok
    client.command("stop")
    time.sleep(0.2)
    before = client.latest_state()
    n0 = before.refusals
    cases = [
        (client.command("path", [[0.5, 0.0]]), "outside workspace on x"),
        (client.command("path", [[0.0, 0.9]]), "outside workspace on y"),
        # within the polygon's bounds (x <= 0.25 m), beyond its slanted edge at the +x, +y corner
        (client.command("path", [[0.0, 0.0], [0.24, 0.28]]), "outside workspace"),
        (client.command("path", [[0.0, 0.0]], speed=0.5), "speed 0.5 above limit 0.1"),
        (client.raw_command(b"{not json"), "not valid JSON"),
        (client.raw_command(b'{"schema": 1, "seq": 99, "client_id": "tester", "kind": "path", "bogus": 1}'),
         "bogus"),
        (client.command("path", [[0.0, 0.0]], client_id="intruder"), "not the holder"),
        (client.command("path", [[0.0, 0.0]], seq=1), "not after"),
    ]
    for rep, why in cases:
        assert not rep.accepted
        assert why in rep.reason, rep.reason
    st = client.wait_state(lambda s: s.refusals >= n0 + len(cases))
    assert st.status == "refused" and st.refusals == n0 + len(cases)  # each refusal counted exactly once
    assert np.linalg.norm(np.array(st.position) - before.position) < 1e-6
    other = EndpointTestClient(mod_router, mod_keys, client_id="other")
    try:
        rep = other.acquire()
        assert not rep.granted and rep.reason == "held by tester"
    finally:
        other.close()


def test_camera_frames_tag_and_camera_info(client, mod_keys):
    assert client.reset(object="D", pose=[0.02, 0.03, 0.5]).ok
    info = decode(CameraInfo, client.query(mod_keys.camera_info("top")))
    client.record_frames()
    truth = client.truth()
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        with client.lock:
            frames = list(client.frames)
        if frames:
            break
        time.sleep(0.05)
    hdr, pix = frames[-1]
    cam = CameraConfig()
    assert (hdr.width, hdr.height, hdr.encoding) == (cam.width, cam.height, "mono8")
    assert (info.width, info.height) == (cam.width, cam.height)
    img = np.frombuffer(pix, np.uint8).reshape(hdr.height, hdr.width)
    det = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11),
                                  cv2.aruco.DetectorParameters())
    corners, ids, _ = det.detectMarkers(img)
    assert list(ids.ravel()) == [4]
    centre = corners[0][0].mean(axis=0)
    # aruco's corner 0 is the AprilTag's (+h, +h): the object's +x, -y corner
    d = corners[0][0][0] - corners[0][0][1]  # from (-h,+h) to (+h,+h): along the tag x axis
    k = np.array([[info.fx, 0, info.cx], [0, info.fy, info.cy], [0, 0, 1]])
    cam_from_table = np.linalg.inv(np.array(info.table_from_camera).reshape(4, 4))
    z = specs.load_builtin("D").tag_height_m
    pc = cam_from_table @ np.array([truth.x, truth.y, z, 1.0])
    uv = (k @ pc[:3])[:2] / pc[2]
    assert np.linalg.norm(centre - uv) < PIX_ATOL
    ahead = cam_from_table @ np.array([truth.x + 0.01 * math.cos(truth.theta),
                                       truth.y + 0.01 * math.sin(truth.theta), z, 1.0])
    uv2 = (k @ ahead[:3])[:2] / ahead[2]
    assert np.dot(uv2 - uv, d) > 0


def test_same_seed_gives_identical_truth(client):
    """Lockstep driven explicitly: the command lands on a known tick, so two runs are bit-identical.

    With auto-ack off the sim waits for our ack (up to ``lockstep_holder_timeout_s``, we hold the
    lease) and takes no physics step: reset, wait for the first clock tick after it, send the command
    tagged with that tick, ack it, then keep acking."""
    runs = []
    for _ in range(2):
        client.auto_ack = False
        try:
            time.sleep(0.3)  # the sim now waits for the ack of the last tick we received
            parked = client.last_tick()
            client.clear()  # nothing recorded from here on predates the reset below
            assert client.reset(object="B", pose=[0.0, 0.0, 0.3], seed=7).ok
            first = client.wait_clock(parked)
            rep = client.command("path", [[-0.16, -0.05], [-0.02, 0.0]], speed=0.1, tick=first.tick)
            assert rep.accepted, rep.reason
            client.ack(first.tick)
        finally:
            client.auto_ack = True
            client.ack(client.last_tick())
        client.wait_state(lambda s, q=rep.seq: s.command_seq == q and s.status == "done", 60)
        time.sleep(0.3)
        with client.lock:
            truths = [t for t in client.truths if t.stamp_s >= first.sim_time_s - 1e-9]
        t0 = truths[0].stamp_s
        runs.append([(round(t.stamp_s - t0, 6), t.x, t.y, t.theta) for t in truths[:30]])
    assert len(runs[0]) == 30
    assert runs[0] == runs[1]


def test_unattended_sim_stands_still(client):
    """Lockstep without a lease holder and without acks: the pending tick is announced again every
    ``--lockstep-timeout-s`` (1 s here) and neither time nor the scene moves."""
    client.auto_ack = False
    try:
        assert client.release().reason == "released"
        time.sleep(0.3)
        before = client.truth()
        with client.lock:
            seen = len(client.clocks)
        time.sleep(2.6)
        with client.lock:
            later = client.clocks[seen:]
        after = client.truth()
        assert len(later) >= 2, later
        assert len({c.tick for c in later}) == 1 and len({c.sim_time_s for c in later}) == 1, later
        assert (after.x, after.y, after.theta, after.stamp_s) == (before.x, before.y, before.theta, before.stamp_s)
    finally:
        assert client.acquire().granted
        client.auto_ack = True
        client.ack(client.last_tick())
    client.wait_clock(later[-1].tick)  # acknowledged: time moves again


def test_invalid_spec_via_reset_and_cli(client, mod_router, mod_keys, tmp_path):
    bad = json.loads(json.dumps(specs.builtin_spec_data("X")))
    bad["parts"].append({"kind": "box", "size_m": [0.1, 0.1], "offset_m": [0, 0, 0.05]})
    before = client.truth()
    rep = client.reset(spec=bad)
    assert not rep.ok and rep.reason.startswith("parts[1].size_m:")
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(bad))
    common = ["--connect", mod_router, "--prefix", mod_keys.prefix]
    out = subprocess.run([str(BIN / "unopush"), "sim", "reset", "--object", str(f), *common],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 1 and "parts[1].size_m" in out.stdout
    after = client.truth()
    assert (after.object, after.x, after.y) == (before.object, before.x, before.y)
    out = subprocess.run([str(BIN / "unopush"), "sim", "truth", "--json", *common], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0 and json.loads(out.stdout)["object"] == before.object
    out = subprocess.run([str(BIN / "unopush"), "sim", "truth", "--connect", mod_router, "--prefix", "uno/nobody"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 3


def test_lost_token_stops_and_frees_the_lease(sim_proc, client, mod_router, mod_keys):
    client.release()
    c2 = EndpointTestClient(mod_router, mod_keys, client_id="mortal")
    assert c2.acquire().granted
    assert client.reset(object="X", pose=[0.1, 0.2, 0.0]).ok
    rep = c2.command("path", [[-0.2, -0.25], [0.15, -0.25]], speed=0.05)
    assert rep.accepted
    client.wait_state(lambda s: s.status == "moving" and s.command_seq == rep.seq)
    c2.close()  # the token disappears
    st = client.wait_state(lambda s: s.status == "stopped" and s.holder is None)
    assert "lease lost" in st.reason
    assert client.acquire().granted


def mesh_spec(path: str) -> dict:
    data = json.loads(json.dumps(specs.builtin_spec_data("X")))
    data["parts"] = [{"kind": "mesh", "file": path, "size_m": [0.1, 0.1, 0.06], "offset_m": [0, 0, 0.03]}]
    return data


def test_a_reset_that_cannot_be_built_or_placed_changes_nothing(sim_proc, client, tmp_path):
    assert client.reset(object="X", pose=[0.05, 0.1, 0.0]).ok
    before = client.truth()
    empty = tmp_path / "empty.obj"
    empty.write_text("")
    cases = [
        (dict(spec=mesh_spec("/etc/passwd")), "parts[0].file: "),  # not a mesh: the spec check refuses it
        (dict(spec=mesh_spec(str(empty))), "parts[0].file: "),
        (dict(object="X", pose=[5.0, 5.0, 0.0]), "pose: "),
        (dict(object="X", pose=[1e300, 0.0, 0.0]), "outside workspace on x"),
        (dict(object="X", pose=[0.0, 0.0, 1e300]), "theta"),
        (dict(pose=[0.0, -0.31, 0.0]), "outside workspace on y"),
    ]
    for request, needle in cases:
        rep = client.reset(**request)
        assert not rep.ok and needle in rep.reason, (request, rep.reason)
    after = client.truth()
    assert after.object == before.object  # still the same object, where it was (resting: sub-nanometre creep)
    assert max(abs(after.x - before.x), abs(after.y - before.y), abs(after.theta - before.theta)) < 1e-9
    assert sim_proc.alive and client.reset(object="X", pose=[0.0, 0.0, 0.0]).ok  # the scene still works
    rep = client.command("path", [[-0.1, 0.0], [-0.08, 0.0]], speed=0.05)
    assert rep.accepted, rep.reason
    client.wait_state(lambda s: s.command_seq == rep.seq and s.status == "done")


def test_hostile_payloads_are_refused_counted_and_answered(client, mod_keys):
    bomb = b'{"schema": 1, "seq": 7, "x": ' + b"[" * 1000 + b"]" * 1000 + b"}"
    n0 = client.latest_state().refusals
    rep = client.raw_command(bomb)
    assert not rep.accepted and "nested" in rep.reason
    lease = decode(LeaseReply, client.query(mod_keys.lease_acquire, bomb))
    assert not lease.granted and "nested" in lease.reason
    reset = decode(SimResetReply, client.query(mod_keys.sim_reset, bomb))
    assert not reset.ok and "nested" in reset.reason
    long_key = json.dumps({"schema": 1, "spec": {**specs.builtin_spec_data("X"), "k" * 5000: 1}}).encode()
    reset = decode(SimResetReply, client.query(mod_keys.sim_reset, long_key))  # the echoed field is cut
    assert not reset.ok and len(reset.reason) <= 1000
    st = client.wait_state(lambda s: s.refusals >= n0 + 1)
    assert st.refusals == n0 + 1
