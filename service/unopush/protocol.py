"""The Zenoh contract of UNO Push: every key expression and every message schema, in one place.

Everything that crosses a process boundary is defined here and documented in ``docs/protocol.md``.
Payloads are UTF-8 JSON objects carrying ``"schema": SCHEMA_VERSION``; camera frames are raw pixel
bytes with a JSON header in the Zenoh attachment. Messages are pydantic models that refuse unknown
fields, wrong types, non-finite numbers and oversize payloads, so a bad message becomes one
:class:`~unopush.errors.ProtocolError` with a field name — never a crash.

Every received payload goes through :func:`decode`: size and nesting depth are bounded *before* the
JSON parser runs (a hostile payload cannot reach the parser's or pydantic's recursion), types are
strict (no ``true`` as an int, ``"0.15"`` as a number or ``1.0`` as the schema; an int may stand for
a float), and the reason of the error is bounded (:data:`MAX_REASON_CHARS`), so every error reply
built from it is itself a valid message.
"""

from __future__ import annotations

import json
import re
from typing import Annotated, Any, Literal, TypeVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from unopush.core.workspace import Workspace
from unopush.errors import ProtocolError

SCHEMA_VERSION = 1
DEFAULT_PREFIX = "uno/panda"
# Control messages are small; anything larger is refused before parsing (camera frames excepted).
MAX_MESSAGE_BYTES = 256 * 1024
# Waypoint lists inside goals and end-effector polylines.
MAX_POINTS = 20_000
# Vertices of a workspace polygon.
MAX_WORKSPACE_VERTICES = 256
# Nesting of JSON arrays and objects: the deepest real message (an object spec) needs 5.
MAX_JSON_DEPTH = 32
# Reasons and error texts are cut to this (the ``Text`` fields hold 1000), with room for a prefix.
MAX_REASON_CHARS = 900
# An echoed value (a bad schema version, a field name) is cut to this inside a reason.
MAX_ECHO_CHARS = 40
# Goal ids name keys (goal/<id>/result) and run-record folders: never a path component like "." or "..".
GOAL_ID_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$"
JSON_ENCODING = "application/json"


class Keys:
    """Key expressions under one robot prefix (``uno/<robot>``)."""

    def __init__(self, prefix: str = DEFAULT_PREFIX):
        self.prefix = prefix.rstrip("/")

    def _k(self, suffix: str) -> str:
        return f"{self.prefix}/{suffix}"

    # goals (service)
    @property
    def goal_send(self) -> str:
        return self._k("goal/send")

    @property
    def goal_cancel(self) -> str:
        return self._k("goal/cancel")

    @property
    def goal_result_query(self) -> str:
        return self._k("goal/result")

    @property
    def goal_status(self) -> str:
        return self._k("goal/status")

    def goal_feedback(self, goal_id: str) -> str:
        return self._k(f"goal/{goal_id}/feedback")

    def goal_result(self, goal_id: str) -> str:
        return self._k(f"goal/{goal_id}/result")

    # status of every process (queryable + 1 Hz heartbeat)
    def status(self, component: str) -> str:
        return self._k(f"status/{component}")

    @property
    def status_all(self) -> str:
        return self._k("status/*")

    # model store (service)
    @property
    def models_index(self) -> str:
        return self._k("models/index")

    def model(self, name: str) -> str:
        return self._k(f"models/item/{name}")

    @property
    def models_item_all(self) -> str:
        return self._k("models/item/*")

    @property
    def models_remove(self) -> str:
        return self._k("models/remove")

    # perception
    @property
    def object_pose(self) -> str:
        return self._k("object/pose")

    # camera endpoint
    def camera_image(self, camera: str = "top") -> str:
        return self._k(f"camera/{camera}/image")

    def camera_info(self, camera: str = "top") -> str:
        return self._k(f"camera/{camera}/info")

    # robot endpoint
    @property
    def ee_cmd(self) -> str:
        return self._k("ee/cmd")

    @property
    def ee_state(self) -> str:
        return self._k("ee/state")

    @property
    def lease_acquire(self) -> str:
        return self._k("lease/acquire")

    @property
    def lease_release(self) -> str:
        return self._k("lease/release")

    def lease_token(self, client_id: str) -> str:
        return self._k(f"lease/holder/{client_id}")

    @property
    def lease_tokens(self) -> str:
        return self._k("lease/holder/*")

    # lockstep clock (sim)
    @property
    def clock(self) -> str:
        return self._k("clock")

    @property
    def clock_ack(self) -> str:
        return self._k("clock/ack")

    # scene control (sim only)
    @property
    def sim_reset(self) -> str:
        return self._k("sim/reset")

    @property
    def sim_truth(self) -> str:
        return self._k("sim/truth")

    # liveliness
    def alive(self, component: str) -> str:
        return self._k(f"alive/{component}")

    @property
    def alive_all(self) -> str:
        return self._k("alive/*")


# ---------------------------------------------------------------------------------------------
# message base and helpers

Finite = Annotated[float, Field(allow_inf_nan=False)]
Point2 = Annotated[list[Finite], Field(min_length=2, max_length=2)]
Point3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]
Interval = Annotated[list[Finite], Field(min_length=2, max_length=2)]  # [min, max]
Name = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.\-]+$")]
GoalId = Annotated[str, Field(min_length=1, max_length=64, pattern=GOAL_ID_PATTERN)]
Text = Annotated[str, Field(max_length=1000)]


class Part(BaseModel):
    """A strict JSON object: unknown fields, wrong types and non-finite numbers are refused."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False, populate_by_name=True)

    def to_dict(self) -> dict[str, Any]:
        return self.model_dump(by_alias=True, mode="json")


class Message(Part):
    """Base of every top-level message: a Part with a schema version."""

    schema_: int = Field(SCHEMA_VERSION, alias="schema")

    def to_bytes(self) -> bytes:
        return self.model_dump_json(by_alias=True).encode()


M = TypeVar("M", bound=Message)


def clip(text: str, limit: int = MAX_REASON_CHARS) -> str:
    """``text`` cut to ``limit`` characters (marked with an ellipsis), for reasons that echo input."""
    return text if len(text) <= limit else text[:limit - 1] + "…"


def _echo(value: Any) -> str:
    return clip(repr(value), MAX_ECHO_CHARS)


# a JSON string (escapes included), or an unterminated one up to the end: every match attempt at a
# quote succeeds and nothing backtracks (possessive), so the scan is linear even for a run of '"\\'
_JSON_STRING = re.compile(rb'"(?:[^"\\]++|\\.?)*+(?:"|\Z)', re.DOTALL)
_NOT_BRACKETS = bytes(b for b in range(256) if b not in b"[]{}")


def json_depth(raw: bytes) -> int:
    """The deepest nesting of arrays and objects in ``raw`` (0 for a scalar), without parsing it:
    strings are cut out, every other byte but brackets dropped, then the depth is a running sum.
    Linear in the size and in C (regex, translate, numpy), so it runs before ``json.loads``."""
    brackets = _JSON_STRING.sub(b"", raw).translate(None, _NOT_BRACKETS)
    if not brackets:
        return 0
    codes = np.frombuffer(brackets, dtype=np.uint8)
    steps = np.where((codes == ord("[")) | (codes == ord("{")), 1, -1)
    return int(np.cumsum(steps).max())


def _object_depth(obj: Any, limit: int) -> int:
    """The nesting depth of a parsed JSON value, iteratively, stopping once it exceeds ``limit``."""
    deepest, stack = 0, [(obj, 1)]
    while stack:
        value, depth = stack.pop()
        children = value.values() if isinstance(value, dict) else value if isinstance(value, list) else None
        if children is None:
            continue
        deepest = max(deepest, depth)
        if deepest > limit:
            return deepest
        stack.extend((child, depth + 1) for child in children)
    return deepest


def parse_json(payload: bytes | bytearray | memoryview | str, *, max_bytes: int = MAX_MESSAGE_BYTES) -> Any:
    """Parse one JSON payload within the limits (size, nesting, no NaN/Infinity), or raise ProtocolError."""
    raw = payload.encode() if isinstance(payload, str) else bytes(payload)
    if len(raw) > max_bytes:
        raise ProtocolError(f"payload of {len(raw)} bytes exceeds the limit of {max_bytes}")
    if not raw:
        raise ProtocolError("empty payload")
    depth = json_depth(raw)
    if depth > MAX_JSON_DEPTH:
        raise ProtocolError(f"payload nested {depth} deep exceeds the limit of {MAX_JSON_DEPTH}")
    try:
        return json.loads(raw, parse_constant=_reject_constant)
    except (ValueError, UnicodeDecodeError, RecursionError) as exc:
        raise ProtocolError(clip(f"not valid JSON: {exc}")) from exc


def decode(cls: type[M], payload: bytes | bytearray | memoryview | str | dict, *,
           max_bytes: int = MAX_MESSAGE_BYTES) -> M:
    """Parse and validate one message, or raise ProtocolError naming the field at fault.

    Strict: a value must have its field's JSON type (an int may stand for a float, nothing else is
    converted); the reason and the field of the error are bounded."""
    if isinstance(payload, dict):
        obj = payload
        depth = _object_depth(obj, MAX_JSON_DEPTH)
        if depth > MAX_JSON_DEPTH:
            raise ProtocolError(f"payload nested {depth} deep exceeds the limit of {MAX_JSON_DEPTH}")
    else:
        obj = parse_json(payload, max_bytes=max_bytes)
    if not isinstance(obj, dict):
        raise ProtocolError("payload must be a JSON object")
    version = obj.get("schema")
    if version is None:
        raise ProtocolError("missing", field="schema")
    if type(version) is not int or version != SCHEMA_VERSION:  # noqa: E721 - bool and float are refused
        raise ProtocolError(f"unsupported schema version {_echo(version)}, this peer speaks {SCHEMA_VERSION}",
                            field="schema")
    try:
        return cls.model_validate(obj, strict=True)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"]) or None
        raise ProtocolError(clip(err["msg"]), field=None if where is None else clip(where, MAX_ECHO_CHARS)) from exc


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not allowed")


# ---------------------------------------------------------------------------------------------
# robot endpoint: lease, end-effector commands and state

# the holder's secret: granted with the lease, carried by every command and the release, so that
# claiming the holder's client id is not enough to move the robot
LeaseSecret = Annotated[str, Field(max_length=64, pattern=r"^[0-9a-f]*$")]


class LeaseRequest(Message):
    """``acquire`` (``lease``: the current secret when renewing a lease this client holds) or ``release``
    (``lease`` required: the holder's secret)."""

    client_id: Name
    lease: LeaseSecret | None = None


class LeaseReply(Message):
    granted: bool
    holder: str | None = None
    reason: Text = ""
    lease: LeaseSecret | None = None  # the secret, only in a grant (to the acquirer)


class EeCommand(Message):
    """End-effector motion at the endpoint's fixed pushing height, table frame, metres.

    ``path``: follow the polyline ``points`` at ``speed_mps``; a new command replaces the running one.
    ``stop``: stop where it is. ``safe``: move to the endpoint's safe (retracted) pose.
    ``tick`` ties a command to a lockstep clock tick (optional). ``lease``: the secret of the holder's
    lease (``LeaseReply.lease``); a command without it is refused as ``not the holder``."""

    seq: Annotated[int, Field(ge=0)]
    client_id: Name
    lease: LeaseSecret = ""
    kind: Literal["path", "stop", "safe"]
    points: Annotated[list[Point2], Field(max_length=MAX_POINTS)] = []
    speed_mps: Annotated[Finite, Field(ge=0.0)] = 0.05
    tick: int | None = None
    sent_wall_s: Finite | None = None


class EeCommandReply(Message):
    seq: int
    accepted: bool
    reason: Text = ""


EeStatus = Literal["idle", "moving", "done", "refused", "stopped", "fault"]


class EeState(Message):
    stamp_s: Finite
    position: Point3
    velocity: Point3
    command_seq: int | None = None
    last_accepted_seq: int | None = None
    last_accepted_sent_wall_s: Finite | None = None
    status: EeStatus
    reason: Text = ""
    holder: str | None = None
    refusals: int = 0


# ---------------------------------------------------------------------------------------------
# camera endpoint

class ImageHeader(Message):
    """Travels as the attachment of a raw frame on ``camera/<cam>/image``; payload = pixels."""

    camera: Name
    seq: int
    stamp_s: Finite           # capture time (sim time in simulation)
    publish_wall_s: Finite    # time.time() at publish, for latency measurements
    width: Annotated[int, Field(gt=0, le=8192)]
    height: Annotated[int, Field(gt=0, le=8192)]
    encoding: Literal["mono8", "rgb8"]
    step: Annotated[int, Field(gt=0)]  # bytes per row


class CameraInfo(Message):
    camera: Name
    width: Annotated[int, Field(gt=0, le=8192)]
    height: Annotated[int, Field(gt=0, le=8192)]
    # pinhole intrinsics in OpenCV's pixel convention (pixel centres at integer coordinates)
    fx: Annotated[Finite, Field(gt=0)]
    fy: Annotated[Finite, Field(gt=0)]
    cx: Finite
    cy: Finite
    distortion: Annotated[list[Finite], Field(max_length=14)] = []  # OpenCV order k1 k2 p1 p2 k3 ...
    # pose of the camera (OpenCV axes: x right, y down, z forward) in the table frame, row-major 4x4
    table_from_camera: Annotated[list[Finite], Field(min_length=16, max_length=16)]
    table_height_m: Finite = 0.0  # z of the table surface in the table frame


# ---------------------------------------------------------------------------------------------
# perception

class PoseQuality(Part):
    ok: bool
    reason: Text = ""
    decision_margin: Finite = 0.0


class ObjectPose(Message):
    """Planar pose of the tracked object in the table frame (m, rad)."""

    seq: int = 0
    stamp_s: Finite             # capture stamp of the frame it came from
    publish_wall_s: Finite
    x: Finite
    y: Finite
    theta: Finite
    tag_id: int = -1
    object: str = ""
    source: Literal["perception", "truth"]
    quality: PoseQuality = PoseQuality(ok=True)


# ---------------------------------------------------------------------------------------------
# simulator scene control and lockstep clock

class Clock(Message):
    tick: Annotated[int, Field(ge=0)]
    sim_time_s: Finite
    tick_s: Annotated[Finite, Field(gt=0)]


class ClockAck(Message):
    tick: Annotated[int, Field(ge=0)]
    client_id: Name


class SimReset(Message):
    object: Name | None = None           # built-in object name
    spec: dict[str, Any] | None = None   # or a whole object spec (docs/objects.md)
    pose: Point3 | None = None           # x, y, theta in the table frame
    seed: int | None = None


class SimResetReply(Message):
    ok: bool
    reason: Text = ""
    object: str | None = None
    pose: Point3 | None = None


class TruthPose(Message):
    """Ground truth from the simulator: for evaluation only."""

    stamp_s: Finite
    object: str
    x: Finite
    y: Finite
    theta: Finite


# ---------------------------------------------------------------------------------------------
# goals (ROS 2 action semantics)

class CircleRef(Part):
    kind: Literal["circle"] = "circle"
    radius_m: Annotated[Finite, Field(gt=0.0, le=1.0)] = 0.15
    clockwise: bool = False


class SquareRef(Part):
    kind: Literal["square"] = "square"
    side_m: Annotated[Finite, Field(gt=0.0, le=1.0)] = 0.2


class LetterRef(Part):
    kind: Literal["letter"] = "letter"
    letter: Literal["R", "I", "C", "E"]
    height_m: Annotated[Finite, Field(gt=0.0, le=1.0)] = 0.2


class WaypointsRef(Part):
    kind: Literal["waypoints"] = "waypoints"
    points: Annotated[list[Annotated[list[Finite], Field(min_length=2, max_length=3)]],
                      Field(min_length=2, max_length=MAX_POINTS)]


ReferenceSpec = Annotated[CircleRef | SquareRef | LetterRef | WaypointsRef, Field(discriminator="kind")]


class ModelSource(Part):
    source: Literal["learn", "model"]
    pushes: Annotated[int, Field(ge=2, le=200)] = 10   # for "learn"
    name: Name | None = None                           # for "model"
    save_as: Name | None = None                        # store the learned/updated model under this name


class AnalyticModelSource(Part):
    """The analytic quasi-static model of an object spec (docs/objects.md; checked when the goal
    builds it): the comparison controller, nothing is learned or stored."""

    source: Literal["analytic"]
    spec: Annotated[dict[str, Any], Field(min_length=1)]


GoalModels = Annotated[ModelSource | AnalyticModelSource, Field(discriminator="source")]


class MpcParams(Part):
    horizon: Annotated[int, Field(ge=1, le=50)] = 20       # L
    samples: Annotated[int, Field(ge=0, le=1000)] = 50     # Q
    seed: Annotated[int, Field(ge=0, le=2**64 - 1)] = 0    # of the goal's generator (numpy refuses negatives)


class Goal(Message):
    """A tracking goal. ``reference`` None means "learn only": explore, fit, save as ``models.save_as``."""

    goal_id: GoalId
    client_id: Name = "anonymous"
    reference: ReferenceSpec | None
    # "object": the reference starts at the object's pose when tracking starts, moved and turned so its
    # first heading lies along the object's (default for shapes);
    # "object_position": moved to start at the object's position, its directions those given (not turned);
    # "table": coordinates are absolute in the table frame (default for waypoint lists);
    # "auto": anchored at the object, then turned about it to keep the largest margin to the workspace
    # edge (up to 0.12 m); shifted only if no turn fits it (unopush.core.placement).
    anchor: Literal["object", "object_position", "table", "auto"] | None = None
    models: GoalModels = ModelSource(source="learn")
    online_update: bool = True
    mpc: MpcParams = MpcParams()
    speed_mps: Annotated[Finite, Field(gt=0.0, le=0.1)] = 0.05
    max_duration_s: Annotated[Finite, Field(gt=0.0, le=3600.0)] = 600.0

    @model_validator(mode="after")
    def _consistent(self) -> Goal:
        if self.models.source == "model" and not self.models.name:
            raise ValueError("models.name is required when models.source is 'model'")
        if self.reference is None and (self.models.source != "learn" or not self.models.save_as):
            raise ValueError("a goal without a reference must learn and name models.save_as")
        return self

    def resolved_anchor(self) -> str:
        if self.reference is None:
            return "object"
        if self.anchor is not None:
            return self.anchor
        return "table" if self.reference.kind == "waypoints" else "object"


class GoalReply(Message):
    goal_id: str
    accepted: bool
    code: Literal["accepted", "invalid", "busy", "unknown_model", "out_of_workspace", "not_ready"]
    reason: Text = ""


class CancelRequest(Message):
    goal_id: GoalId | None = None   # None cancels every active goal


class CancelReply(Message):
    cancelled: list[str]
    # cancelled, but still winding down (stop, retract, release) when the reply was sent: their results follow
    stopping: list[str] = []
    reason: Text = ""


class ResultRequest(Message):
    goal_id: GoalId
    wait: bool = False


GoalState = Literal["accepted", "exploring", "tracking", "succeeded", "aborted", "canceled"]
TERMINAL_STATES = ("succeeded", "aborted", "canceled")


class GoalFeedback(Message):
    goal_id: str
    state: GoalState
    tick: int
    pushes: int
    progress: Finite
    error_mm: Finite
    mae_mm: Finite
    pose: Point3
    compute_ms: Finite
    tick_late_ms: Finite | None = None  # wall clock: how late this tick woke after its slot; None in lockstep


class GoalResult(Message):
    goal_id: str
    status: GoalState
    reason: Text = ""
    mae_mm: Finite | None = None
    max_error_mm: Finite | None = None
    steps: int = 0
    duration_s: Finite = 0.0
    pose_source: str = ""
    record: str | None = None
    model: str | None = None
    timing: dict[str, Finite] = {}


class GoalSummary(Part):
    goal_id: str
    state: GoalState
    reason: Text = ""


class GoalStatusList(Message):
    goals: list[GoalSummary]


# ---------------------------------------------------------------------------------------------
# status heartbeat and model store

class WorkspaceRegion(Part):
    """Where the pusher may go, table frame (m): a convex polygon with counter-clockwise ``vertices``
    (boundary included). ``x`` and ``y`` are its bounds [min, max], so a reader that knows only
    rectangles keeps working: a rectangle's four vertices are exactly its bounds."""

    kind: Literal["polygon"] = "polygon"
    vertices: Annotated[list[Point2], Field(min_length=3, max_length=MAX_WORKSPACE_VERTICES)]
    x: Interval
    y: Interval

    @model_validator(mode="after")
    def _valid_polygon(self) -> WorkspaceRegion:
        bounds = self.to_workspace().bounds  # ValueError: not a convex counter-clockwise polygon
        if (tuple(self.x), tuple(self.y)) != bounds:
            raise ValueError(f"x and y must be the bounds of the vertices, {[list(b) for b in bounds]}")
        return self

    @classmethod
    def from_workspace(cls, ws: Workspace) -> WorkspaceRegion:
        (x0, x1), (y0, y1) = ws.bounds
        return cls(vertices=[list(v) for v in ws.vertices], x=[x0, x1], y=[y0, y1])

    def to_workspace(self) -> Workspace:
        return Workspace.polygon(self.vertices)


class EndpointInfo(Part):
    """What a client of a robot endpoint needs to know, published in its ``status/endpoint`` (see
    ``ComponentStatus.endpoint``); endpoint-specific extras stay in ``ComponentStatus.detail``."""

    kind: Literal["sim", "franka"]
    mode: Literal["lockstep", "realtime"]
    workspace: WorkspaceRegion
    push_height_m: Annotated[Finite, Field(ge=0.0)]          # pusher tip above the table while pushing
    pusher_radius_m: Annotated[Finite, Field(gt=0.0)]
    speed_limit_mps: Annotated[Finite, Field(gt=0.0)]        # faster commands are refused
    max_path_length_m: Annotated[Finite, Field(gt=0.0)]      # longer paths are refused
    retract_m: Annotated[Finite, Field(ge=0.0)]              # "safe" lifts the tip by this much
    command_timeout_s: Annotated[Finite, Field(ge=0.0)]      # moving without a command this long: stop (0: off)
    tick_s: Annotated[Finite, Field(gt=0.0)] | None = None   # the sim's lockstep tick of sim time


class ComponentStatus(Message):
    component: str
    state: str
    version: str
    pid: int
    uptime_s: Finite
    counters: dict[str, int] = {}
    timing: dict[str, Finite] = {}
    detail: dict[str, Any] = {}
    endpoint: EndpointInfo | None = None  # robot endpoints only


class ModelSummary(Part):
    name: str
    object: str = ""
    created: str = ""
    pushes: int = 0
    checksum: str = ""
    source_goal: str | None = None


class ModelIndex(Message):
    models: list[ModelSummary]


class ModelRequest(Message):
    name: Name


class ModelReply(Message):
    """A stored model: its summary and the full serialised models (``unopush.models/1`` dict)."""

    summary: ModelSummary
    model: dict[str, Any]


class ModelRemoveReply(Message):
    removed: bool
    reason: Text = ""


class ErrorReply(Message):
    error: Text
    field: str | None = None
