"""The simulator endpoint: the robot + camera + scene contract of UNO Push over Zenoh, backed by PyBullet.

Threads: Zenoh callbacks only validate against plain Python state (the robot contract's
:class:`~unopush.endpoint.contract_server.RobotContractServer`, shared with the Franka bridge, and its
thread-safe :class:`~unopush.endpoint.guard.CommandGuard`) and enqueue;
one physics thread owns the PyBullet client and does every step, render and publish.
"""

from __future__ import annotations

import logging
import os
import queue
import threading
import time
from typing import Any

import zenoh
from unopush import __version__ as VERSION  # one version for every process
from unopush.endpoint.contract_server import RobotContractServer, query_payload
from unopush.endpoint.guard import GuardLimits
from unopush.endpoint.motion import Motion, command_timed_out
from unopush.errors import ProtocolError, SpecError
from unopush.protocol import (
    CameraInfo,
    Clock,
    ClockAck,
    ComponentStatus,
    EeState,
    EndpointInfo,
    ImageHeader,
    Keys,
    ObjectPose,
    SimReset,
    SimResetReply,
    TruthPose,
    WorkspaceRegion,
    clip,
    decode,
)
from unopush.transport.session import ZenohConfig, open_session

from unopush_sim import spec as specs
from unopush_sim.config import SimConfig
from unopush_sim.placement import placement_reason
from unopush_sim.scene import Scene

log = logging.getLogger("unopush_sim")

STATUS_PERIOD_S = 1.0      # wall, status heartbeat and camera info
WAIT_SLICE_S = 0.005       # wall, granularity of the lockstep wait


class SimEndpoint:
    def __init__(self, cfg: SimConfig, initial_spec: specs.ObjectSpec):
        self.cfg = cfg
        self.keys = Keys(cfg.prefix)
        self.spec = initial_spec
        self.pose = tuple(cfg.pose)
        self.seed = cfg.seed
        self.started = time.monotonic()
        self._stop = threading.Event()
        self._ack = threading.Condition()
        self._ack_tick = -1
        self._resets: queue.SimpleQueue = queue.SimpleQueue()
        # the robot contract's Zenoh side (lease, ee/cmd through the guard, state and status), shared
        # with the Franka bridge
        limits = GuardLimits(workspace=cfg.scene.workspace, speed_limit_mps=cfg.speed_limit_mps,
                             max_path_length_m=cfg.max_path_length_m, lease_token_grace_s=cfg.lease_token_grace_s)
        self.contract = RobotContractServer(self.keys, limits, lambda: self._status_bytes or self._status().to_bytes())
        self.guard = self.contract.guard
        self.counters = {"ticks": 0, "frames": 0, "resets": 0, "steps": 0, "lockstep_timeouts": 0}
        self.timing: dict[str, float] = {}
        self._truth: TruthPose | None = None
        self._camera_info: CameraInfo | None = None
        self._status_bytes = b""
        self.scene: Scene | None = None
        self.motion: Motion | None = None
        self._last_accept_sim = 0.0
        self._frame_seq = 0
        self._pose_seq = 0
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._info = self.info()  # fixed by the configuration

    # -- lifecycle --------------------------------------------------------------------------------

    def start(self) -> None:
        self.session = open_session(ZenohConfig(connect=self.cfg.connect))
        k, s = self.keys, self.session
        drop = zenoh.CongestionControl.DROP
        self.pub_image = s.declare_publisher(k.camera_image(self.cfg.scene.camera.name), congestion_control=drop)
        self.pub_info = s.declare_publisher(k.camera_info(self.cfg.scene.camera.name))
        self.pub_truth = s.declare_publisher(k.sim_truth, congestion_control=drop)
        self.pub_pose = s.declare_publisher(k.object_pose, congestion_control=drop)
        self.pub_clock = s.declare_publisher(k.clock)
        self._entities = [
            *self.contract.declare(s),
            s.declare_queryable(k.sim_reset, self._on_reset),
            s.declare_queryable(k.sim_truth, self._on_truth_query),
            s.declare_queryable(k.camera_info(self.cfg.scene.camera.name), self._on_info_query),
            s.declare_subscriber(k.clock_ack, self._on_ack),
        ]
        self.thread = threading.Thread(target=self._physics_main, name="physics", daemon=True)
        self.thread.start()
        if not self._ready.wait(120):
            raise RuntimeError("physics thread did not start")
        if self._error is not None:
            raise self._error
        self._tokens_alive = [self.contract.declare_alive(s)]
        if self.cfg.camera:
            self._tokens_alive.append(s.liveliness().declare_token(k.alive("camera")))

    def stop(self) -> None:
        self._stop.set()
        with self._ack:
            self._ack.notify_all()
        if getattr(self, "thread", None) is not None:
            self.thread.join(10)
        try:
            self.session.close()
        except Exception:  # noqa: BLE001 - closing at shutdown
            pass

    def wait(self) -> None:
        while not self._stop.is_set() and self.thread.is_alive():
            self._stop.wait(0.2)

    # -- Zenoh callbacks (never touch PyBullet) --------------------------------------------------------

    def _on_reset(self, query: zenoh.Query) -> None:
        """Validate a reset completely (message, spec, pose) before anything changes; the physics thread
        then builds the new object's shapes (a mesh PyBullet cannot load is refused there) and swaps
        it in only when they exist."""
        try:
            req = decode(SimReset, query_payload(query))
            if req.object is not None and req.spec is not None:
                raise SpecError("give either object or spec, not both", "object")
            if req.spec is not None:
                spec = specs.parse_spec(req.spec)
            elif req.object is not None:
                spec = specs.load_builtin(req.object)
            else:
                spec = self.spec
            pose = tuple(req.pose) if req.pose is not None else (0.0, 0.0, 0.0)
            why = placement_reason(spec, pose, self.cfg.scene.workspace, self.cfg.scene)
            if why:
                raise ProtocolError(why)
        except (ProtocolError, SpecError) as exc:
            query.reply(query.key_expr, SimResetReply(ok=False, reason=clip(str(exc))).to_bytes())
            return
        except Exception as exc:  # noqa: BLE001 - a hostile spec must get a reply, not kill the callback
            log.exception("reset validation failed")
            query.reply(query.key_expr, SimResetReply(ok=False, reason=clip(f"invalid reset: {exc}")).to_bytes())
            return
        self._resets.put((query, spec, pose, req.seed))  # replied by the physics thread

    def _on_truth_query(self, query: zenoh.Query) -> None:
        t = self._truth
        if t is not None:
            query.reply(query.key_expr, t.to_bytes())

    def _on_info_query(self, query: zenoh.Query) -> None:
        info = self._camera_info
        if info is not None:
            query.reply(query.key_expr, info.to_bytes())

    def _on_ack(self, sample: zenoh.Sample) -> None:
        try:
            ack = decode(ClockAck, sample.payload.to_bytes())
        except ProtocolError:
            return
        with self._ack:
            if ack.tick > self._ack_tick:
                self._ack_tick = ack.tick
                self._ack.notify_all()

    # -- physics thread -------------------------------------------------------------------------------

    def _physics_main(self) -> None:
        try:
            self.scene = Scene(self.cfg.scene)
            self._do_reset(self.spec, self.pose, self.seed)
            self._ready.set()
            if self.cfg.mode == "realtime":
                self._run_realtime()
            else:
                self._run_lockstep()
        except BaseException as exc:  # noqa: BLE001 - reported to the main thread
            self._error = exc
            log.exception("physics thread failed")
            self._ready.set()
            self._stop.set()
        finally:
            if self.scene is not None:
                self.scene.close()

    def _do_reset(self, spec: specs.ObjectSpec, pose: tuple, seed: int | None) -> None:
        sc = self.scene
        shapes = sc.object_shapes(spec)  # SpecError if PyBullet cannot load it: nothing changed yet
        home = sc.home()
        sc.reset_arm(home)
        sc.set_tip_target(home)
        sc._tip_prev = home.copy()
        sc.load_object(spec, pose, shapes)
        self.motion = Motion(self.cfg.scene.push_height_m, self.cfg.scene.retract_m, home)
        sc.step()  # puts the pusher at home
        sc.set_object_pose(pose)
        if sc.obstacles is not None:
            sc.obstacles.reset()
        self.spec, self.pose = spec, pose
        if seed is not None:
            self.seed = seed
        self.counters["resets"] += 1
        self.contract.drop_commands_of()
        self._update_truth()
        self._publish_camera_info()

    def _process_resets(self) -> bool:
        did = False
        while True:
            try:
                query, spec, pose, seed = self._resets.get_nowait()
            except queue.Empty:
                return did
            try:
                self._do_reset(spec, pose, seed)
                reply = SimResetReply(ok=True, object=spec.name, pose=list(pose))
            except SpecError as exc:  # its shapes could not be built: the old object is still there
                reply = SimResetReply(ok=False, reason=clip(str(exc)))
            except Exception as exc:  # noqa: BLE001 - a failing reset is reported, not fatal
                log.exception("reset failed")
                reply = SimResetReply(ok=False, reason=clip(f"reset failed: {exc}"))
            query.reply(query.key_expr, reply.to_bytes())
            query.drop()
            did = True

    def _check_lease(self) -> None:
        lost = self.guard.take_lease_lost()
        if lost:
            self.contract.drop_commands_of(lost)
            if self.motion.moving:
                self.motion.stop("lease lost")

    def _apply_cmds(self) -> None:
        for cmd in self.contract.take_commands():
            self._last_accept_sim = self.scene.sim_time
            if cmd.kind == "path":
                self.motion.path(cmd.points, cmd.speed_mps, cmd.seq)
            elif cmd.kind == "stop":
                self.motion.stop("stop command", seq=cmd.seq)
            else:
                self.motion.safe(self.cfg.speed_limit_mps, cmd.seq)

    def _physics_step(self) -> None:
        m, sc = self.motion, self.scene
        if command_timed_out(m, m.moving, sc.sim_time - self._last_accept_sim, self.cfg.command_timeout_s):
            m.stop("command timeout")
        sc.set_tip_target(m.advance(sc.dt))
        sc.step()
        self.counters["steps"] += 1

    def _steps_per(self, period_s: float) -> int:
        return max(1, round(period_s * self.cfg.scene.physics_hz))

    def _run_lockstep(self) -> None:
        cfg = self.cfg
        n_steps = self._steps_per(cfg.tick_s)
        state_every = self._steps_per(1.0 / cfg.state_hz)
        tick = 0
        next_status = 0.0
        while not self._stop.is_set():
            self._process_resets()
            self._check_lease()
            t0 = time.perf_counter()
            self._publish_frame_outputs()
            self._publish_state()
            self.pub_clock.put(Clock(tick=tick, sim_time_s=self.scene.sim_time, tick_s=cfg.tick_s).to_bytes())
            self.counters["ticks"] += 1
            outcome = self._wait_ack(tick)
            if self._stop.is_set():
                break
            # idle: nobody acked nor holds the lease: time stands still, tick n is re-announced
            if outcome != "idle":
                if outcome != "reset":
                    self._apply_cmds()
                    for k in range(n_steps):
                        self._physics_step()
                        if (k + 1) % state_every == 0 and k + 1 < n_steps:
                            self._publish_state()
                self.timing["lockstep_tick_ms"] = (time.perf_counter() - t0) * 1000
                tick += 1
            # the heartbeat also when idle: status/endpoint answers with its snapshot, which must not freeze
            if time.monotonic() >= next_status:
                next_status = time.monotonic() + STATUS_PERIOD_S
                self._heartbeat()

    def _wait_ack(self, tick: int) -> str:
        """Wait for ClockAck{tick >= n}. Returns "acked"; "reset" if a reset happened meanwhile (no
        physics then, the next tick shows the new scene); "timeout" if a lease holder did not ack
        within ``lockstep_holder_timeout_s`` (long: a loaded machine must not advance physics before
        the holder's command for the tick arrived; physics steps anyway so a stuck client cannot
        freeze the robot's motion forever); "idle" if nobody acked within ``lockstep_timeout_s``
        while nobody holds the lease: the tick is re-announced without physics, so an unattended
        sim stands still and a goal always starts from the scene its reset left (runs repeat).
        ``lockstep_timeout_s = 0`` keeps the free-running mode: physics steps without waiting."""
        start = time.monotonic()
        while not self._stop.is_set():
            holder = self.guard.holder is not None
            budget = self.cfg.lockstep_holder_timeout_s if holder else self.cfg.lockstep_timeout_s
            with self._ack:
                if self._ack_tick >= tick:
                    return "acked"
                left = start + budget - time.monotonic()
                if left <= 0:
                    self.counters["lockstep_timeouts"] += 1
                    return "timeout" if holder or budget <= 0 else "idle"  # 0: free running
                self._ack.wait(min(WAIT_SLICE_S * 4, left))
            if self._process_resets():
                return "reset"
            self._check_lease()
        return "acked"

    def _run_realtime(self) -> None:
        cfg = self.cfg
        dt = cfg.scene.dt
        state_every = self._steps_per(1.0 / cfg.state_hz)
        truth_every = self._steps_per(1.0 / cfg.truth_hz)
        frame_every = self._steps_per(1.0 / cfg.camera_hz)
        t0 = time.monotonic()
        k = 0
        next_status = 0.0
        while not self._stop.is_set():
            if self._process_resets():
                t0, k = time.monotonic(), 0
            self._check_lease()
            self._apply_cmds()
            self._physics_step()
            k += 1
            if k % state_every == 0:
                self._publish_state()
            if k % frame_every == 0:
                self._publish_frame_outputs()
            elif k % truth_every == 0:
                self._update_truth(publish=True)
            if time.monotonic() >= next_status:
                next_status = time.monotonic() + STATUS_PERIOD_S
                self._heartbeat()
            lag = t0 + k * dt - time.monotonic()
            if lag > 0:
                time.sleep(lag)
            elif lag < -0.5:  # far behind (slow machine): do not try to catch up
                t0, k = time.monotonic(), 0

    # -- publishing (physics thread) ------------------------------------------------------------------

    def _update_truth(self, publish: bool = False) -> TruthPose:
        st = self.scene.object_state()
        self._truth = TruthPose(stamp_s=self.scene.sim_time, object=self.spec.name, x=st.x, y=st.y, theta=st.theta)
        if publish:
            self.pub_truth.put(self._truth.to_bytes())
        return self._truth

    def _publish_frame_outputs(self) -> None:
        truth = self._update_truth(publish=True)
        now = time.time()
        if self.cfg.camera:
            cam = self.cfg.scene.camera
            t = time.perf_counter()
            img = self.scene.render(cam)
            self.timing["render_ms"] = (time.perf_counter() - t) * 1000
            hdr = ImageHeader(camera=cam.name, seq=self._frame_seq, stamp_s=truth.stamp_s, publish_wall_s=time.time(),
                              width=cam.width, height=cam.height, encoding=cam.encoding,
                              step=cam.width * (3 if cam.encoding == "rgb8" else 1))
            self.pub_image.put(img.tobytes(), attachment=hdr.to_bytes())
            self._frame_seq += 1
            self.counters["frames"] += 1
        if self.cfg.truth_as_pose:
            self.pub_pose.put(ObjectPose(seq=self._pose_seq, stamp_s=truth.stamp_s, publish_wall_s=now, x=truth.x,
                                         y=truth.y, theta=truth.theta, tag_id=self.spec.tag.id,
                                         object=self.spec.name, source="truth").to_bytes())
            self._pose_seq += 1

    def _publish_state(self) -> None:
        pos, vel = self.scene.tip_state()
        m = self.motion
        g = self.guard.view()
        status, reason = g.overlay(m.status, m.reason)
        msg = EeState(stamp_s=self.scene.sim_time, position=[float(v) for v in pos],
                      velocity=[float(v) for v in vel], command_seq=m.command_seq, last_accepted_seq=g.last_seq,
                      last_accepted_sent_wall_s=g.last_sent_wall_s, status=status, reason=reason[:1000],
                      holder=g.holder, refusals=g.refusals)
        self.contract.publish_state(msg.to_bytes())

    def _publish_camera_info(self) -> None:
        cam = self.cfg.scene.camera
        m = self.scene.camera_model(cam)
        self._camera_info = CameraInfo(camera=cam.name, width=cam.width, height=cam.height, fx=m["fx"], fy=m["fy"],
                                       cx=m["cx"], cy=m["cy"],
                                       table_from_camera=[float(v) for v in m["table_from_camera"].ravel()])
        self.pub_info.put(self._camera_info.to_bytes())

    def info(self) -> EndpointInfo:
        """What a client needs to know about this endpoint (``ComponentStatus.endpoint``)."""
        cfg, sc = self.cfg, self.cfg.scene
        return EndpointInfo(kind="sim", mode=cfg.mode, workspace=WorkspaceRegion.from_workspace(sc.workspace),
                            push_height_m=sc.push_height_m, pusher_radius_m=sc.pusher_radius_m,
                            speed_limit_mps=cfg.speed_limit_mps, max_path_length_m=cfg.max_path_length_m,
                            retract_m=sc.retract_m, command_timeout_s=cfg.command_timeout_s, tick_s=cfg.tick_s)

    def detail(self) -> dict[str, Any]:
        """The sim's own extras of its status: the scene it simulates."""
        detail = {"object": self.spec.name, "tag_id": self.spec.tag.id, "camera": self.cfg.camera, "seed": self.seed}
        if self.scene is not None and self.scene.obstacles is not None:
            detail["obstacles"] = self.scene.obstacles.summary()
        if self.cfg.scene.tool is not None:
            detail["tool"] = self.cfg.scene.tool.text
        return detail

    def _status(self) -> ComponentStatus:
        return ComponentStatus(component="endpoint", state="running" if self._ready.is_set() else "starting",
                               version=VERSION, pid=os.getpid(), uptime_s=time.monotonic() - self.started,
                               counters={**self.counters, **self.guard.counters()}, timing=dict(self.timing),
                               detail=self.detail(), endpoint=self._info)

    def _heartbeat(self) -> None:
        self._status_bytes = self._status().to_bytes()
        self.contract.publish_status(self._status_bytes)
        if self._camera_info is not None:
            self.pub_info.put(self._camera_info.to_bytes())

