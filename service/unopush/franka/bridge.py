"""The Franka bridge: the robot contract of UNO Push (``docs/protocol.md``) served over Zenoh for a real
Franka arm through franky-control (libfranka).

Threads: Zenoh callbacks only run the robot contract's shared server
(:class:`~unopush.endpoint.contract_server.RobotContractServer`: lease, the
:class:`~unopush.endpoint.guard.CommandGuard`, status) and enqueue accepted commands; ONE robot
thread owns the ``franky.Robot`` and makes every franky call (connect, move, stop, recover, state
reads) and publishes ``ee/state`` at ``state_hz``.

Motion: a ``path`` command drives the shared :class:`~unopush.endpoint.motion.Motion` reference
along the polyline at ``speed_mps`` (table frame, fixed push height); every ``1/stream_hz`` the
thread sends an asynchronous Absolute ``CartesianMotion`` to the base-frame pose ``lead_m`` ahead of
the reference, each target replacing the previous one (smooth, because it never asks the arm to
come to rest while the path continues), never past the next waypoint, and held at a corner sharper
than 20° until the trailing arm has reached it (so corners are not cut). The reference waits while
the arm trails it by more than ``hold_lead_m``, so a slow arm (or a simulator slower than real
time) follows the path, late.
``stop``, lease loss, command timeout (not during a ``safe`` retract) and a tracking error beyond
``max_tracking_error_m`` stop the arm with a ``CartesianStopMotion`` (falling back to
``robot.stop()`` + ``recover_from_errors()``). franky exceptions become
:class:`~unopush.errors.EndpointError` here, are reported as status ``fault`` with the reason, and the
bridge recovers (``recover_from_errors``, reconnect) instead of exiting.
"""

from __future__ import annotations

import logging
import math
import os
import threading
import time
from typing import Any

import numpy as np

from unopush import __version__ as VERSION  # one version for every process
from unopush.endpoint.contract_server import RobotContractServer
from unopush.endpoint.guard import GuardLimits
from unopush.endpoint.motion import Motion, command_timed_out
from unopush.errors import EndpointError
from unopush.franka.config import FrankaConfig
from unopush.protocol import ComponentStatus, EeCommand, EeState, EndpointInfo, Keys, WorkspaceRegion
from unopush.transport.session import ZenohConfig, open_session

log = logging.getLogger("unopush.franka")

STATUS_PERIOD_S = 1.0
CORNER_DEG = 20.0     # a turn sharper than this is a corner the arm must reach before heading on
MAX_DT_PERIODS = 2.0  # the reference advances by at most this many cycle periods per cycle
Z_SNAP_M = 0.001   # a measured tip this close to the push height counts as "at push height"


def _ahead(pos: np.ndarray, waypoints: list[np.ndarray], dist: float) -> np.ndarray:
    """The point ``dist`` further along the segment pos → next waypoint, never past that waypoint:
    a target beyond a corner would make the trailing arm cut it."""
    p = np.asarray(pos, dtype=float)
    if not waypoints:
        return p.copy()
    w = waypoints[0]
    seg = float(np.linalg.norm(w - p))
    if seg <= dist or seg == 0:
        return w.copy()
    return p + (w - p) * (dist / seg)


def _turn_deg(a: np.ndarray, b: np.ndarray) -> float:
    na, nb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
    if na < 1e-9 or nb < 1e-9:
        return 0.0
    return math.degrees(math.acos(max(-1.0, min(1.0, float(np.dot(a, b)) / (na * nb)))))


class FrankaBridge:
    def __init__(self, cfg: FrankaConfig):
        self.cfg = cfg
        self.keys = Keys(cfg.prefix)
        self.started = time.monotonic()
        limits = GuardLimits(workspace=cfg.workspace, speed_limit_mps=cfg.speed_limit_mps,
                             max_path_length_m=cfg.max_path_length_m, lease_token_grace_s=cfg.lease_token_grace_s)
        self.contract = RobotContractServer(self.keys, limits, lambda: self._status_bytes or self._status().to_bytes())
        self.guard = self.contract.guard
        self._stop = threading.Event()
        self._connected = threading.Event()
        self._first_attempt = threading.Event()
        self.robot: Any = None
        self.motion: Motion | None = None
        self.fault = ""                       # non-empty: status "fault" with this reason
        self._streaming = False               # targets are being sent (moving or settling on the last point)
        self._last_cmd_s = 0.0
        self._next_stream_s = 0.0
        self._next_connect_s = 0.0
        self._pos = np.zeros(3)               # measured tip, table frame
        self._vel = np.zeros(3)
        self._final: np.ndarray | None = None
        self._corner: np.ndarray | None = None   # a sharp corner the reference passed and the arm not yet
        self.counters = {"cycles": 0, "targets": 0, "stops": 0, "faults": 0, "recoveries": 0, "connects": 0,
                         "overruns": 0, "holds": 0}
        self.timing: dict[str, float] = {}
        self._status_bytes = b""
        self._franky: Any = None
        self.thread: threading.Thread | None = None
        self._info = self.info()  # fixed by the configuration

    # -- lifecycle --------------------------------------------------------------------------------

    def start(self) -> None:
        self.session = open_session(ZenohConfig(connect=self.cfg.connect))
        s = self.session
        self._entities = self.contract.declare(s)
        self.thread = threading.Thread(target=self._robot_main, name="robot", daemon=True)
        self.thread.start()
        self._first_attempt.wait(self.cfg.connect_timeout_s)
        self._connected.wait(self.cfg.connect_timeout_s)
        self._alive = self.contract.declare_alive(s)

    @property
    def connected(self) -> bool:
        return self._connected.is_set()

    def stop(self) -> None:
        """Stop the robot (on the robot thread), then close Zenoh."""
        self._stop.set()
        if self.thread is not None:
            self.thread.join(15)
        try:
            self.session.close()
        except Exception:  # noqa: BLE001 - closing at shutdown
            pass

    # -- Zenoh callbacks (never touch franky) -----------------------------------------------------------

    # -- franky boundary (robot thread only) ----------------------------------------------------------

    def _call(self, what: str, fn, *args, **kw):
        """Run one franky call; any exception becomes an EndpointError naming the call."""
        try:
            return fn(*args, **kw)
        except Exception as exc:  # noqa: BLE001 - franky raises many unrelated types: translate them all
            if isinstance(exc, self._network_errors()):
                self._disconnect()
            raise EndpointError(f"{what}: {type(exc).__name__}: {exc}") from exc

    def _network_errors(self) -> tuple[type[BaseException], ...]:
        f = self._franky
        return (f.NetworkException, f.IncompatibleVersionException) if f is not None else ()

    def _disconnect(self) -> None:
        self.robot = None
        self._connected.clear()
        self._streaming = False

    def _connect(self) -> None:
        try:
            import franky
        except ImportError as exc:
            raise EndpointError(f"franky-control is not installed ({exc}): pip install 'unopush[franka]'") from exc
        self._franky = franky
        rt = franky.RealtimeConfig.Ignore
        robot = self._call(f"connect to {self.cfg.host}", franky.Robot, self.cfg.host, realtime_config=rt)
        self._call("recover_from_errors", robot.recover_from_errors)
        robot.relative_dynamics_factor = self.cfg.relative_dynamics_factor
        self.robot = robot
        self.counters["connects"] += 1
        self._measure()
        self.motion = Motion(self.cfg.push_height_m, self.cfg.retract_m, self._snap(self._pos))
        self.fault = ""
        self._connected.set()

    def _measure(self) -> None:
        cs = self._call("read state", lambda: self.robot.current_cartesian_state)
        tp = self.cfg.table_pose
        self._pos = tp.to_table(np.asarray(cs.pose.end_effector_pose.translation, dtype=float))
        self._vel = tp.vec_to_table(np.asarray(cs.velocity.end_effector_twist.linear, dtype=float))

    def _snap(self, p: np.ndarray) -> np.ndarray:
        q = np.array(p, dtype=float)
        if abs(q[2] - self.cfg.push_height_m) < Z_SNAP_M:
            q[2] = self.cfg.push_height_m
        return q

    def _send_target(self, p_table: np.ndarray) -> None:
        f = self._franky
        target = f.Affine(self.cfg.table_pose.to_base(p_table), np.asarray(self.cfg.tool_quat_xyzw, dtype=float))
        self._call("move", self.robot.move, f.CartesianMotion(target, f.ReferenceType.Absolute), asynchronous=True)
        self.counters["targets"] += 1

    def _halt(self, reason: str, seq: int | None = None) -> None:
        """Stop the arm where it is (robot thread)."""
        if self.motion is not None:
            self.motion.stop(reason, seq=seq)
        was = self._streaming
        self._streaming = False
        self._final = None
        if self.robot is None:
            return
        self.counters["stops"] += 1
        if was or self._call("is_in_control", lambda: self.robot.is_in_control):
            try:
                self._call("stop motion", self.robot.move, self._franky.CartesianStopMotion(), asynchronous=True)
                self._call("join stop", self.robot.join_motion)
            except EndpointError as exc:
                log.warning("stop motion failed (%s); robot.stop() + recover", exc)
                try:
                    self._call("stop", self.robot.stop)
                except EndpointError:
                    pass
                self._call("recover_from_errors", self.robot.recover_from_errors)
        self._measure()
        self.motion.pos = self._snap(self._pos)

    # -- robot thread -------------------------------------------------------------------------------

    def _robot_main(self) -> None:
        period = 1.0 / self.cfg.state_hz
        next_t = time.monotonic()
        next_status = 0.0
        prev = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            dt, prev = min(now - prev, MAX_DT_PERIODS * period), now  # a stall never makes the reference jump
            t0 = time.perf_counter()
            try:
                if self.robot is None:
                    if now >= self._next_connect_s:
                        self._next_connect_s = now + self.cfg.reconnect_period_s
                        try:
                            self._connect()
                        finally:
                            self._first_attempt.set()
                else:
                    self._cycle(now, dt)
            except EndpointError as exc:
                self._on_fault(str(exc))
            except Exception as exc:  # noqa: BLE001 - the bridge must stay up: report and go on
                log.exception("robot cycle failed")
                self._on_fault(f"internal: {type(exc).__name__}: {exc}")
            self._publish_state()
            self.counters["cycles"] += 1
            self.timing["cycle_ms"] = (time.perf_counter() - t0) * 1000
            if now >= next_status:
                next_status = now + STATUS_PERIOD_S
                self._heartbeat()
            next_t += period
            lag = next_t - time.monotonic()
            if lag > 0:
                self._stop.wait(lag)
            else:
                self.counters["overruns"] += 1
                if lag < -0.5:
                    next_t = time.monotonic()
        self._shutdown()

    def _shutdown(self) -> None:
        try:
            if self.robot is not None:
                self._halt("shutdown")
        except EndpointError as exc:
            log.warning("stop at shutdown failed: %s", exc)
        self._publish_state()

    def _on_fault(self, reason: str) -> None:
        log.warning("fault: %s", reason)
        self.fault = reason[:900]
        self.counters["faults"] += 1
        self._streaming = False
        self._final = None
        if self.motion is not None:
            self.motion.stop(reason)
        self._drain()

    def _drain(self) -> list[EeCommand]:
        return self.contract.take_commands()

    def _recover(self) -> None:
        self._call("recover_from_errors", self.robot.recover_from_errors)
        self.counters["recoveries"] += 1
        self._measure()
        self.motion.pos = self._snap(self._pos)
        self.fault = ""

    def _cycle(self, now: float, dt: float) -> None:
        cfg, m = self.cfg, self.motion
        lost = self.guard.take_lease_lost()
        if lost:
            self.contract.drop_commands_of(lost)  # a new holder's command queued meanwhile stays
            if m.moving or self._streaming:
                self._halt("lease lost")
        for cmd in self._drain():
            self._last_cmd_s = now
            if cmd.kind == "stop":
                self._halt("stop command", seq=cmd.seq)
                continue
            if self.fault:
                self._recover()
            if not self._streaming:
                m.pos = self._snap(self._pos)  # start from where the tip really is
            if cmd.kind == "path":
                m.path(cmd.points, cmd.speed_mps, cmd.seq)
            else:
                m.safe(cfg.default_speed_mps, cmd.seq)
            self._final = m.waypoints[-1].copy() if m.waypoints else None
            self._streaming = True
            self._corner = None
            self._next_stream_s = now
        if command_timed_out(m, m.moving or self._streaming, now - self._last_cmd_s, cfg.command_timeout_s):
            self._halt("command timeout")
        self._measure()
        if not self._streaming:
            return
        if m.moving and float(np.linalg.norm(m.pos - self._pos)) <= cfg.hold_lead_m:
            before, start = list(m.waypoints), m.pos.copy()
            m.advance(dt)  # else hold the reference until the arm catches up (slow arm or simulator)
            passed = len(before) - len(m.waypoints)
            if passed > 0 and len(m.waypoints) > 0:
                corner = before[passed - 1]
                incoming = corner - (before[passed - 2] if passed >= 2 else start)
                if _turn_deg(incoming, m.waypoints[0] - corner) > CORNER_DEG:
                    self._corner = corner  # the trailing arm must reach it before heading on
        elif m.moving:
            self.counters["holds"] += 1
        if self._corner is not None and float(np.linalg.norm(self._pos - self._corner)) < cfg.corner_tol_m:
            self._corner = None
        if float(np.linalg.norm(m.pos - self._pos)) > cfg.max_tracking_error_m:
            err = float(np.linalg.norm(m.pos - self._pos))
            self._halt(f"tracking error {err * 1000:.1f} mm above {cfg.max_tracking_error_m * 1000:.0f} mm")
            self.fault = m.reason
            return
        if now >= self._next_stream_s:
            self._next_stream_s = now + 1.0 / cfg.stream_hz
            if self._corner is not None:
                target = self._corner
            elif m.moving:
                target = _ahead(m.pos, m.waypoints, cfg.lead_m)
            else:
                target = m.pos
            self._send_target(target)
        if not m.moving and self._final is not None and \
                float(np.linalg.norm(self._pos - self._final)) < cfg.arrive_tol_m and \
                float(np.linalg.norm(self._vel)) < cfg.arrive_speed_mps:
            self._streaming = False  # arrived: the last target brings the arm to rest there

    # -- publishing (robot thread) --------------------------------------------------------------------

    def _ee_status(self) -> tuple[str, str, int | None]:
        m = self.motion
        if self.fault:
            return "fault", self.fault, m.command_seq if m is not None else None
        if self.robot is None or m is None:
            return "fault", f"not connected to {self.cfg.host}", None
        status = m.status
        if status == "done" and self._streaming:
            status = "moving"  # the reference is at the end; the arm is still arriving
        return status, m.reason, m.command_seq

    def _publish_state(self) -> None:
        status, reason, seq = self._ee_status()
        g = self.guard.view()
        if status != "fault":
            status, reason = g.overlay(status, reason)
        msg = EeState(stamp_s=time.time(), position=[float(v) for v in self._pos],
                      velocity=[float(v) for v in self._vel], command_seq=seq, last_accepted_seq=g.last_seq,
                      last_accepted_sent_wall_s=g.last_sent_wall_s, status=status, reason=reason[:1000],
                      holder=g.holder, refusals=g.refusals)
        self.contract.publish_state(msg.to_bytes())

    def info(self) -> EndpointInfo:
        """What a client needs to know about this endpoint (``ComponentStatus.endpoint``)."""
        c = self.cfg
        return EndpointInfo(kind="franka", mode="realtime", workspace=WorkspaceRegion.from_workspace(c.workspace),
                            push_height_m=c.push_height_m, pusher_radius_m=c.pusher_radius_m,
                            speed_limit_mps=c.speed_limit_mps, max_path_length_m=c.max_path_length_m,
                            retract_m=c.retract_m, command_timeout_s=c.command_timeout_s)

    def detail(self) -> dict[str, Any]:
        """The bridge's own extras of its status: the robot link and the motion settings."""
        c = self.cfg
        tp = c.table_pose
        return {"host": c.host, "connected": self.connected, "fault": self.fault, "state_hz": c.state_hz,
                "stream_hz": c.stream_hz, "relative_dynamics_factor": c.relative_dynamics_factor,
                "default_speed_mps": c.default_speed_mps,
                "table_pose": {"x": tp.x, "y": tp.y, "z": tp.z, "yaw": tp.yaw}}

    def _status(self) -> ComponentStatus:
        state = "running" if self.connected and not self.fault else ("fault" if self.fault else "connecting")
        return ComponentStatus(component="endpoint", state=state, version=VERSION, pid=os.getpid(),
                               uptime_s=time.monotonic() - self.started,
                               counters={**self.counters, **self.guard.counters()},
                               timing={k: v for k, v in self.timing.items() if math.isfinite(v)},
                               detail=self.detail(), endpoint=self._info)

    def _heartbeat(self) -> None:
        self._status_bytes = self._status().to_bytes()
        self.contract.publish_status(self._status_bytes)
