"""The Foxglove channels of a push run, shared by the run records (an MCAP file per goal) and the live
view (a WebSocket server): one set of topics, schemas and conversions, whichever sink listens.

Frames: everything is in the ``table`` frame (metres, z up, the table surface at z = 0); the
transforms ``table → object`` and ``table → pusher`` follow the object pose and the end-effector
state. Foxglove types (protobuf, schema ``foxglove.*``) for what the 3D panel draws, JSON with the
JSON schemas of the contract's pydantic models (schema ``unopush.*``) for what plots and raw
message panels read. Each method takes the contract's message as a dict (``Model.to_dict()``) and
the log time in ns (wall clock).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import foxglove
from foxglove.channels import FrameTransformsChannel, PoseInFrameChannel, SceneUpdateChannel
from foxglove.messages import (
    Color,
    FrameTransform,
    FrameTransforms,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    PoseInFrame,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    Timestamp,
    Vector3,
)

from unopush.protocol import EeState, Goal, GoalFeedback, GoalResult, ObjectPose

FRAME = "table"
OBJECT_FRAME = "object"
PUSHER_FRAME = "pusher"
PATH_STEP_M = 0.001  # the drawn object path keeps a point only this far from the previous one (bounded size)

COMMAND_SCHEMA: dict[str, Any] = {
    "title": "unopush.Command", "type": "object",
    "description": "the pusher path the service commanded at one tick (table frame, m)",
    "properties": {"tick": {"type": "integer"}, "speed_mps": {"type": "number"}, "phase": {"type": "string"},
                   "step": {"type": "string", "description": "the executor's phase: reposition, hop, approach, "
                            "push, done (empty when none ran)"},
                   "path": {"type": "array", "items": {"type": "array", "items": {"type": "number"}}},
                   "plan": {"type": "object", "description": "on ticks that planned a new control: the MPC's "
                            "choice (unopush.core.plan_note.PlanNote; costs in m, control in rad)",
                            "properties": {"control": {"type": "array", "items": {"type": "number"}},
                                           "cost": {"type": "number"},
                                           "greedy_cost": {"type": ["number", "null"]},
                                           "keep_cost": {"type": ["number", "null"]},
                                           "median_cost": {"type": ["number", "null"]},
                                           "relaxed": {"type": "boolean"},
                                           "progress_index": {"type": "integer"},
                                           "target_index": {"type": "integer"},
                                           "predicted_end": {"type": "array", "items": {"type": "number"}}}}},
}


def json_schema(model: type) -> dict[str, Any]:
    """The JSON schema of a contract model as it is serialised (aliases, e.g. ``schema``), named ``unopush.<Model>``."""
    schema = model.model_json_schema(by_alias=True, mode="serialization")
    schema["title"] = f"unopush.{model.__name__}"
    return schema


COLORS = {"reference": Color(r=0.1, g=0.1, b=0.1, a=1.0), "tracking": Color(r=0.12, g=0.47, b=0.71, a=1.0),
          "exploring": Color(r=0.6, g=0.6, b=0.6, a=1.0), "command": Color(r=1.0, g=0.5, b=0.05, a=1.0),
          "workspace": Color(r=0.17, g=0.63, b=0.17, a=1.0)}


def stamp(t_ns: int) -> Timestamp:
    return Timestamp(t_ns // 1_000_000_000, t_ns % 1_000_000_000)


def yaw(theta: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(theta / 2), w=math.cos(theta / 2))


def points3(xy: Sequence[Sequence[float]], z: float = 0.0) -> list[Point3]:
    return [Point3(x=float(p[0]), y=float(p[1]), z=z) for p in xy]


def line_entity(entity_id: str, xy: Sequence[Sequence[float]], t_ns: int, color: str, *, loop: bool = False,
                z: float = 0.0, thickness_px: float = 2.0) -> SceneEntity:
    kind = LinePrimitiveLineType.LineLoop if loop else LinePrimitiveLineType.LineStrip
    line = LinePrimitive(type=kind, thickness=thickness_px, scale_invariant=True, points=points3(xy, z),
                         color=COLORS[color])
    return SceneEntity(timestamp=stamp(t_ns), frame_id=FRAME, id=entity_id, lines=[line])


class RunChannels:
    """The channels of one sink's context, and the object path drawn so far (per goal state)."""

    def __init__(self, context: foxglove.Context | None = None):
        ctx = {"context": context} if context is not None else {}
        self.object_pose = PoseInFrameChannel("/object/pose", **ctx)
        self.pusher_pose = PoseInFrameChannel("/pusher/pose", **ctx)
        self.tf = FrameTransformsChannel("/tf", **ctx)
        self.scene = {topic: SceneUpdateChannel(topic, **ctx)
                      for topic, schema in FOXGLOVE_TOPICS.items() if schema == "foxglove.SceneUpdate"}
        self.json = {topic: foxglove.Channel(topic, schema=schema, **ctx) for topic, schema in json_schemas().items()}
        self.paths: dict[str, list[tuple[float, float]]] = {}
        self._pusher_xyz: tuple[float, float, float] | None = None

    # -- one call per contract message ------------------------------------------------------------
    def goal(self, goal: dict[str, Any], t_ns: int) -> None:
        self.paths = {}
        self.json["/goal"].log(goal, log_time=t_ns)

    def workspace(self, vertices: Sequence[Sequence[float]], t_ns: int) -> None:
        """The workspace polygon (counter-clockwise vertices) as a closed line on the table."""
        self._scene("/workspace", line_entity("workspace", vertices, t_ns, "workspace", loop=True), t_ns)

    def reference(self, reference: dict[str, Any], t_ns: int) -> None:
        """The reference ``{"points": [[x, y, (theta)], ...]}`` as a line on the table."""
        self._scene("/reference", line_entity("reference", reference["points"], t_ns, "reference"), t_ns)

    def pose(self, pose: dict[str, Any], t_ns: int) -> None:
        """An ObjectPose: the pose in the table frame, its detail (source, quality, stamps), the transforms."""
        position = Vector3(x=pose["x"], y=pose["y"], z=0.0)
        self.object_pose.log(PoseInFrame(timestamp=stamp(t_ns), frame_id=FRAME,
                                         pose=Pose(position=position, orientation=yaw(pose["theta"]))), log_time=t_ns)
        self.json["/object/pose/detail"].log(pose, log_time=t_ns)
        transforms = [FrameTransform(timestamp=stamp(t_ns), parent_frame_id=FRAME, child_frame_id=OBJECT_FRAME,
                                     translation=position, rotation=yaw(pose["theta"]))]
        if self._pusher_xyz is not None:
            transforms.append(self._pusher_transform(t_ns))
        self.tf.log(FrameTransforms(transforms=transforms), log_time=t_ns)

    def ee_state(self, state: dict[str, Any], t_ns: int) -> None:
        """An EeState: the JSON state, the pusher's position (as a pose) and its transform."""
        x, y, z = (float(v) for v in state["position"])
        self._pusher_xyz = (x, y, z)
        self.json["/ee/state"].log(state, log_time=t_ns)
        self.pusher_pose.log(PoseInFrame(timestamp=stamp(t_ns), frame_id=FRAME,
                                         pose=Pose(position=Vector3(x=x, y=y, z=z), orientation=yaw(0.0))),
                             log_time=t_ns)
        self.tf.log(FrameTransforms(transforms=[self._pusher_transform(t_ns)]), log_time=t_ns)

    def command(self, command: dict[str, Any], t_ns: int) -> None:
        """The path commanded at a tick: JSON, and a line at the pusher's height (replacing the last one)."""
        self.json["/command"].log(command, log_time=t_ns)
        path = command.get("path") or []
        if path:
            z = self._pusher_xyz[2] if self._pusher_xyz is not None else 0.0
            self._scene("/pusher/command", line_entity("command", path, t_ns, "command", z=z), t_ns)

    def feedback(self, feedback: dict[str, Any], t_ns: int) -> None:
        """A GoalFeedback: JSON (plot ``/feedback.error_mm`` etc.), and its pose extends the object path."""
        self.json["/feedback"].log(feedback, log_time=t_ns)
        path = self.paths.setdefault(feedback["state"], [])
        x, y = feedback["pose"][0], feedback["pose"][1]
        if not path or math.hypot(x - path[-1][0], y - path[-1][1]) >= PATH_STEP_M:
            path.append((x, y))

    def object_path(self, t_ns: int) -> None:
        """The object path so far, one line per goal state (call it at a low rate: it is the whole path)."""
        entities = [line_entity(f"path/{state}", xy, t_ns, state if state in COLORS else "tracking")
                    for state, xy in self.paths.items() if len(xy) >= 2]
        if entities:
            self.scene["/object/path"].log(SceneUpdate(entities=entities), log_time=t_ns)

    def result(self, result: dict[str, Any], t_ns: int) -> None:
        self.object_path(t_ns)
        self.json["/result"].log(result, log_time=t_ns)

    def close(self) -> None:
        """Close every channel. foxglove-sdk keeps each JSON ``foxglove.Channel`` in a module-level
        registry (by id) that closing does not empty: without dropping them there, every goal's
        record would leave its JSON channels (and their schemas) in memory for good."""
        registry = getattr(foxglove.channel, "_channels_by_id", {})
        for channel in (self.object_pose, self.pusher_pose, self.tf, *self.scene.values(), *self.json.values()):
            registry.pop(channel.id(), None)
            channel.close()
        self.paths = {}

    # -- helpers ----------------------------------------------------------------------------------
    def _pusher_transform(self, t_ns: int) -> FrameTransform:
        x, y, z = self._pusher_xyz
        return FrameTransform(timestamp=stamp(t_ns), parent_frame_id=FRAME, child_frame_id=PUSHER_FRAME,
                              translation=Vector3(x=x, y=y, z=z), rotation=yaw(0.0))

    def _scene(self, topic: str, entity: SceneEntity, t_ns: int) -> None:
        self.scene[topic].log(SceneUpdate(entities=[entity]), log_time=t_ns)


def json_schemas() -> dict[str, dict[str, Any]]:
    """topic -> JSON schema of every JSON channel."""
    models = {"/goal": Goal, "/object/pose/detail": ObjectPose, "/ee/state": EeState, "/feedback": GoalFeedback,
              "/result": GoalResult}
    return {**{topic: json_schema(model) for topic, model in models.items()}, "/command": COMMAND_SCHEMA}


FOXGLOVE_TOPICS = {"/object/pose": "foxglove.PoseInFrame", "/pusher/pose": "foxglove.PoseInFrame",
                   "/tf": "foxglove.FrameTransforms", "/workspace": "foxglove.SceneUpdate",
                   "/reference": "foxglove.SceneUpdate", "/object/path": "foxglove.SceneUpdate",
                   "/pusher/command": "foxglove.SceneUpdate"}


def topics() -> dict[str, str]:
    """topic -> schema name of every channel (the docs and the tests list them)."""
    return {**FOXGLOVE_TOPICS, **{topic: schema["title"] for topic, schema in json_schemas().items()}}
