"""The PyBullet world: table box, Panda with a pusher rod, one object, the top camera.

Owned by exactly one thread (the physics thread of the endpoint, or a test). No Zenoh here.
Table frame = world frame: origin at the centre of the table-top surface, z up.
"""

from __future__ import annotations

import math
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pybullet as p
import pybullet_data
from unopush.errors import SpecError

from unopush_sim import render as raster
from unopush_sim.config import CameraConfig, SceneConfig
from unopush_sim.friction import friction_wrench, support_world
from unopush_sim.obstacles import Obstacles
from unopush_sim.spec import TAG_BORDER_CELLS, TAG_CELLS, ObjectSpec
from unopush_sim.tool import free_pusher_shapes, urdf_elements

TABLE_COLOR = (0.55, 0.55, 0.52, 1.0)
PANDA_REST = (0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785)
FRICTION_AT_BOTTOM = 0.0  # friction acts at the centre of mass (no tipping couple)
PROXY_MASS_KG = 1e-3
IK_ITERS = 6
IK_TOL_M = 1e-5
HIDDEN_VISUAL = '<visual><origin xyz="0 0 0"/><geometry><sphere radius="0.0001"/></geometry></visual>'


def apriltag_image(tag_id: int, cell_px: int = 16) -> np.ndarray:
    """A true tag36h11 image as libapriltag sees it (10 x 10 cells incl. the white border), uint8.

    OpenCV's DICT_APRILTAG_36h11 marker is the AprilTag rotated by 180 degrees, hence the rotation."""
    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    marker = cv2.aruco.generateImageMarker(d, tag_id, TAG_CELLS * cell_px, borderBits=1)
    marker = np.rot90(marker, 2)
    b = TAG_BORDER_CELLS * cell_px
    return cv2.copyMakeBorder(np.ascontiguousarray(marker), b, b, b, b, cv2.BORDER_CONSTANT, value=255)


def tag_atlas(tag_id: int, cell_px: int = 16) -> np.ndarray:
    """Texture atlas for a GEOM_BOX: its +z face samples u in [0.75, 1], v in [0, 0.25] (v = 0 is the
    bottom row of the image), mirrored; the tag tile is flipped so that, seen from above, the tag reads
    as a true AprilTag with its x axis along the box x axis (checked by tests/sim)."""
    tag = apriltag_image(tag_id, cell_px)
    s = tag.shape[0]
    atlas = np.full((4 * s, 4 * s), 255, np.uint8)
    atlas[3 * s:, 3 * s:] = tag[::-1]  # flipped vertically (measured: the other 7 flips read wrong)
    return atlas


@dataclass(frozen=True)
class ObjectShapes:
    """The PyBullet collision and visual shapes of an object spec, built before the old object goes."""

    spec: ObjectSpec
    collision: int
    visual: int


def _mesh_field(spec: ObjectSpec) -> str:
    """The spec field to blame when shapes fail to load: the mesh part's file if there is one mesh."""
    meshes = [i for i, part in enumerate(spec.parts) if part.kind == "mesh"]
    return f"parts[{meshes[0]}].file" if len(meshes) == 1 else "parts"


@dataclass
class ObjectState:
    x: float
    y: float
    theta: float
    vx: float
    vy: float
    omega: float


VISIBLE_TIP_M = 0.03  # drawn length of the pusher rod when the arm is hidden (m)


def _write_panda_urdf(cfg: SceneConfig, folder: Path) -> Path:
    src_dir = Path(pybullet_data.getDataPath()) / "franka_panda"
    text = (src_dir / "panda.urdf").read_text()
    if not cfg.arm_visible:
        # without a <visual>, PyBullet would draw the collision meshes: give each link a speck instead
        text = re.sub(r"<visual>.*?</visual>", HIDDEN_VISUAL, text, flags=re.S)
    r, length = cfg.pusher_radius_m, cfg.pusher_length_m
    # like the arm, the rod above its tip would hide tags from the top camera: with the arm hidden
    # only the lowest VISIBLE_TIP_M of the rod is drawn (the part that touches objects)
    seen = length if cfg.arm_visible else min(length, VISIBLE_TIP_M)
    tool = urdf_elements(cfg.tool, length / 2) if cfg.tool is not None else ""
    extra = f"""
  <link name="pusher">
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
    <visual><origin xyz="0 0 {(length - seen) / 2}"/><geometry><cylinder radius="{r}" length="{seen}"/></geometry>
      <material name="pusher_grey"><color rgba="0.2 0.2 0.2 1"/></material></visual>
    <collision><origin xyz="0 0 {length / 2}"/><geometry><sphere radius="{r}"/></geometry></collision>{tool}
  </link>
  <joint name="pusher_joint" type="fixed"><parent link="panda_hand"/><child link="pusher"/>
    <origin xyz="0 0 {0.10 + length / 2}"/></joint>
  <link name="pusher_tip">
    <inertial><mass value="0.001"/><inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/></inertial>
  </link>
  <joint name="pusher_tip_joint" type="fixed"><parent link="pusher"/><child link="pusher_tip"/>
    <origin xyz="0 0 {length / 2}"/></joint>
</robot>"""
    text = text.replace("</robot>", extra)
    (folder / "meshes").symlink_to(src_dir / "meshes")
    out = folder / "panda_pusher.urdf"
    out.write_text(text)
    return out


class Scene:
    """One PyBullet DIRECT client with the table, the pusher (Panda or free rod) and one object."""

    def __init__(self, cfg: SceneConfig):
        self.cfg = cfg
        self.cid = p.connect(p.DIRECT)
        try:
            self.renderer = raster.open_renderer(self.cid, cfg.renderer, cfg.camera)  # before the first body
        except Exception:
            p.disconnect(physicsClientId=self.cid)
            raise
        self._tmp = tempfile.TemporaryDirectory(prefix="unopush_sim_")
        self.tmp = Path(self._tmp.name)
        self.dt = cfg.dt
        self.sim_time = 0.0
        self.steps = 0
        self.spec: ObjectSpec | None = None
        self.body: int | None = None
        self.tag_body: int | None = None
        self._textures: dict[int, int] = {}
        self._com_local = np.zeros(3)
        self._izz = 1e-3
        self._tip_target = self.home()
        self._tip_prev = self._tip_target.copy()
        self._build()
        # created after the table and the pusher, so a scene without them has the same bodies as before
        self.obstacles = Obstacles(self.cid, cfg.obstacles, self.dt) if cfg.obstacles else None

    def home(self) -> np.ndarray:
        """Where the pusher waits after start and reset: the workspace's -x edge, y = 0, lifted."""
        return np.array([self.cfg.workspace.x[0], 0.0, self.cfg.push_height_m + self.cfg.retract_m])

    # -- construction -----------------------------------------------------------------------------

    def _build(self) -> None:
        c = self.cid
        p.resetSimulation(physicsClientId=c)
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        p.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSolverIterations=50, enableConeFriction=1,
                                    deterministicOverlappingPairs=1, physicsClientId=c)
        sx, sy, sz = self.cfg.table_size_m
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[sx / 2, sy / 2, sz / 2], physicsClientId=c)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=[sx / 2, sy / 2, sz / 2], rgbaColor=TABLE_COLOR,
                                  physicsClientId=c)
        self.table = p.createMultiBody(0, col, vis, [self.cfg.table_center_x_m, 0, -sz / 2], physicsClientId=c)
        self._zero_friction(self.table, -1)
        if self.cfg.arm:
            self._build_arm()
        else:
            self._build_free_pusher()
        self._set_pusher_kinematic(self._tip_target, np.zeros(3), first=True)
        self._tip_meas = self._measure_tip()
        self._tip_vel = np.zeros(3)

    def _zero_friction(self, body: int, link: int, lateral: float = 0.0) -> None:
        p.changeDynamics(body, link, lateralFriction=lateral, spinningFriction=0.0, rollingFriction=0.0,
                         restitution=0.0, physicsClientId=self.cid)

    def _build_arm(self) -> None:
        c = self.cid
        urdf = _write_panda_urdf(self.cfg, self.tmp)
        bx, by = self.cfg.panda_base_xy
        self.robot = p.loadURDF(str(urdf), [bx, by, 0.0], useFixedBase=True, physicsClientId=c)
        n = p.getNumJoints(self.robot, physicsClientId=c)
        names = [p.getJointInfo(self.robot, i, physicsClientId=c)[12].decode() for i in range(n)]
        self.tip_link = names.index("pusher_tip")
        self.rod_link = names.index("pusher")
        self.joints = [i for i in range(n) if p.getJointInfo(self.robot, i, physicsClientId=c)[2] != p.JOINT_FIXED]
        info = [p.getJointInfo(self.robot, j, physicsClientId=c) for j in self.joints]
        self.lower = np.array([i[8] for i in info])
        self.upper = np.array([i[9] for i in info])
        for link in range(-1, n):  # only the rod touches the world
            if link != self.rod_link:
                p.setCollisionFilterGroupMask(self.robot, link, 0, 0, physicsClientId=c)
        self._zero_friction(self.robot, self.rod_link, lateral=1.0)
        self.orn_down = p.getQuaternionFromEuler([math.pi, 0, 0])
        self.reset_arm()

    def reset_arm(self, tip: np.ndarray | None = None) -> None:
        """Joints back to the rest configuration, at rest, then (``tip`` given) solved by IK from
        there to put the pusher tip at ``tip``. IK starts from the current joints, so a reset that
        kept them would make the next run depend on the previous one (below IK_TOL_M, but contact
        amplifies it)."""
        if not self.cfg.arm:
            return
        rest = list(PANDA_REST) + [0.02, 0.02]
        for j, q in zip(self.joints, rest, strict=True):
            p.resetJointState(self.robot, j, q, 0.0, physicsClientId=self.cid)
        self.q = np.array(rest)
        if tip is not None:
            self.q = self._ik(np.asarray(tip, dtype=float))

    def _build_free_pusher(self) -> None:
        c = self.cid
        r, length = self.cfg.pusher_radius_m, self.cfg.pusher_length_m
        if self.cfg.tool is not None:
            col, vis = free_pusher_shapes(p, c, self.cfg.tool, r, length)
        else:
            col = p.createCollisionShape(p.GEOM_SPHERE, radius=r, collisionFramePosition=[0, 0, -length / 2],
                                         physicsClientId=c)
            vis = p.createVisualShape(p.GEOM_CYLINDER, radius=r, length=length, rgbaColor=[0.2, 0.2, 0.2, 1],
                                      physicsClientId=c)
        self.robot = p.createMultiBody(5.0, col, vis, [0, 0, length / 2], physicsClientId=c)
        self._zero_friction(self.robot, -1, lateral=1.0)

    def _texture(self, tag_id: int) -> int:
        if tag_id not in self._textures:
            path = self.tmp / f"tag36h11_{tag_id}.png"
            cv2.imwrite(str(path), tag_atlas(tag_id))
            self._textures[tag_id] = p.loadTexture(str(path), physicsClientId=self.cid)
        return self._textures[tag_id]

    def _tag_body(self, spec: ObjectSpec) -> int:
        """The tag: a thin textured plate (visual only), moved onto the object before each render. The
        EGL renderer maps a box's texture by its vertex normals, not through the atlas: there the
        plate is its top face alone, a UV-mapped quad (render.py)."""
        c = self.cid
        if self.renderer.name == "egl":
            quad = raster.write_tag_quad(self.tmp, spec.tag.id, apriltag_image(spec.tag.id))
            vis = raster.tag_quad_visual(c, quad, spec.tag.plate_m)
            return p.createMultiBody(0, -1, vis, [0, 0, -1], physicsClientId=c)
        half = spec.tag.plate_m / 2
        tvis = p.createVisualShape(p.GEOM_BOX, halfExtents=[half, half, 0.0005], physicsClientId=c)
        body = p.createMultiBody(0, -1, tvis, [0, 0, -1], physicsClientId=c)
        p.changeVisualShape(body, -1, textureUniqueId=self._texture(spec.tag.id), rgbaColor=[1, 1, 1, 1],
                            physicsClientId=c)
        return body

    def object_shapes(self, spec: ObjectSpec) -> ObjectShapes:
        """Create the collision and visual shapes of ``spec`` without touching the scene's bodies:
        a mesh PyBullet cannot load (a missing, empty or non-mesh file) raises SpecError here, so a
        failed reset leaves the old object in place."""
        c = self.cid
        com = np.array(spec.com_offset_m)
        kinds, sizes, radii, lengths, files, scales, frames, orns, colors = [], [], [], [], [], [], [], [], []
        for part in spec.parts:
            frames.append(list(np.array(part.offset_m) - com))
            orns.append(p.getQuaternionFromEuler([0, 0, part.yaw_rad]))
            colors.append(list(part.color))
            half = [s / 2 for s in part.size_m]
            if part.kind == "box":
                kinds.append(p.GEOM_BOX)
            elif part.kind == "cylinder":
                kinds.append(p.GEOM_CYLINDER)
            else:
                kinds.append(p.GEOM_MESH)
            sizes.append(half)
            radii.append(part.size_m[0] / 2)
            lengths.append(part.size_m[2])
            files.append(part.mesh_file or "")
            scales.append(list(part.mesh_scale))
        # a cylinder rests on the table through its inscribed square prism: Bullet's box-box contact is
        # yaw-invariant, its cylinder-box contact is not (the footprint friction is ours anyway)
        ckinds = [p.GEOM_BOX if k == p.GEOM_CYLINDER else k for k in kinds]
        csizes = [[pt.size_m[0] / 2 / math.sqrt(2), pt.size_m[1] / 2 / math.sqrt(2), pt.size_m[2] / 2]
                  if pt.kind == "cylinder" else hs for pt, hs in zip(spec.parts, sizes, strict=True)]
        try:
            col = p.createCollisionShapeArray(ckinds, radii=radii, halfExtents=csizes, lengths=lengths,
                                              fileNames=files, meshScales=scales, collisionFramePositions=frames,
                                              collisionFrameOrientations=orns, physicsClientId=c)
        except p.error as exc:
            raise SpecError(f"PyBullet cannot load the object's shapes ({exc}); a mesh must be a readable "
                            "Wavefront .obj with faces", _mesh_field(spec)) from exc
        try:
            vis = p.createVisualShapeArray(kinds, radii=radii, halfExtents=sizes, lengths=lengths, fileNames=files,
                                           meshScales=scales, rgbaColors=colors, visualFramePositions=frames,
                                           visualFrameOrientations=orns, physicsClientId=c)
        except p.error as exc:
            p.removeCollisionShape(col, physicsClientId=c)
            raise SpecError(f"PyBullet cannot load the object's visual shapes ({exc})", _mesh_field(spec)) from exc
        return ObjectShapes(spec, col, vis)

    def _contact_proxies(self, spec: ObjectSpec, com: np.ndarray) -> list[tuple[int, list[float], tuple]]:
        """(collision shape, position, orientation) of the links that alone touch the pusher when a part
        is a cylinder; none otherwise (the base itself touches it).

        Bullet's sphere-box contact is exact but sphere-cylinder contact (GJK) is not: a cylinder part
        spanning the push height touches the pusher through a sphere proxy of its radius centred at the
        push height. A filter excludes the pusher from the whole base, not from one of its parts, so
        every other part then touches the pusher through a link of its own shape (a cylinder above or
        below the push height: Bullet's cylinder). The links collide with nothing but the pusher."""
        if not any(pt.kind == "cylinder" for pt in spec.parts):
            return []
        c, h = self.cid, self.cfg.push_height_m
        proxies = []
        for pt in spec.parts:
            frame = [pt.offset_m[0] - com[0], pt.offset_m[1] - com[1], pt.offset_m[2] - com[2]]
            orn = p.getQuaternionFromEuler([0, 0, pt.yaw_rad])
            if pt.kind == "cylinder" and pt.bottom_z <= h < pt.top_z:
                shape = p.createCollisionShape(p.GEOM_SPHERE, radius=pt.size_m[0] / 2, physicsClientId=c)
                frame, orn = [frame[0], frame[1], h - com[2]], (0, 0, 0, 1)
            elif pt.kind == "cylinder":
                shape = p.createCollisionShape(p.GEOM_CYLINDER, radius=pt.size_m[0] / 2, height=pt.size_m[2],
                                               physicsClientId=c)
            elif pt.kind == "box":
                shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=[s / 2 for s in pt.size_m], physicsClientId=c)
            else:
                shape = p.createCollisionShape(p.GEOM_MESH, fileName=pt.mesh_file, meshScale=list(pt.mesh_scale),
                                               physicsClientId=c)
            proxies.append((shape, frame, orn))
        return proxies

    def load_object(self, spec: ObjectSpec, pose: tuple[float, float, float],
                    shapes: ObjectShapes | None = None) -> None:
        """Replace the object by ``spec`` at planar ``pose`` (object frame in the table frame). The new
        shapes are built first (or given, from :meth:`object_shapes`): if they cannot be, SpecError is
        raised and the old object stays."""
        c = self.cid
        if shapes is None:
            shapes = self.object_shapes(spec)
        if shapes.spec is not spec:
            raise ValueError("shapes built for another spec")
        col, vis = shapes.collision, shapes.visual
        if self.body is not None:
            p.removeBody(self.body, physicsClientId=c)
            p.removeBody(self.tag_body, physicsClientId=c)
        com = np.array(spec.com_offset_m)
        self._com_local = com
        proxies = self._contact_proxies(spec, com)
        n = len(proxies)
        # a link without a visual would be drawn with its collision shape: give it a speck instead
        speck = p.createVisualShape(p.GEOM_SPHERE, radius=1e-4, rgbaColor=[0, 0, 0, 0], physicsClientId=c)
        self.body = p.createMultiBody(
            spec.mass_kg, col, vis, [0, 0, com[2]],
            linkMasses=[PROXY_MASS_KG] * n, linkCollisionShapeIndices=[s for s, _, _ in proxies],
            linkVisualShapeIndices=[speck] * n, linkPositions=[f for _, f, _ in proxies],
            linkOrientations=[o for _, _, o in proxies], linkInertialFramePositions=[[0, 0, 0]] * n,
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * n, linkParentIndices=[0] * n,
            linkJointTypes=[p.JOINT_FIXED] * n, linkJointAxis=[[0, 0, 1]] * n, physicsClientId=c)
        pusher_link = self.rod_link if self.cfg.arm else -1
        # always set: PyBullet reuses body ids and keeps filter pairs of a removed body
        p.setCollisionFilterPair(self.body, self.robot, -1, pusher_link, 0 if n else 1, physicsClientId=c)
        for k in range(n):
            p.setCollisionFilterPair(self.body, self.table, k, -1, 0, physicsClientId=c)
            self._zero_friction(self.body, k, lateral=spec.friction.pusher_mu)
        self._zero_friction(self.body, -1, lateral=spec.friction.pusher_mu)
        p.changeDynamics(self.body, -1, linearDamping=0.0, angularDamping=0.0,
                         spinningFriction=spec.friction.spinning, rollingFriction=spec.friction.rolling,
                         physicsClientId=c)
        self._izz = float(p.getDynamicsInfo(self.body, -1, physicsClientId=c)[2][2])
        self.tag_body = self._tag_body(spec)
        self.spec = spec
        self.set_object_pose(pose)

    def set_object_pose(self, pose: tuple[float, float, float]) -> None:
        x, y, th = pose
        cx, cy = self._rot(th) @ self._com_local[:2]
        p.resetBasePositionAndOrientation(self.body, [x + cx, y + cy, self._com_local[2] + 1e-4],
                                          p.getQuaternionFromEuler([0, 0, th]), physicsClientId=self.cid)
        p.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0], physicsClientId=self.cid)

    @staticmethod
    def _rot(th: float) -> np.ndarray:
        c, s = math.cos(th), math.sin(th)
        return np.array([[c, -s], [s, c]])

    # -- state --------------------------------------------------------------------------------------

    def object_state(self) -> ObjectState:
        c = self.cid
        pos, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=c)
        lin, ang = p.getBaseVelocity(self.body, physicsClientId=c)
        th = p.getEulerFromQuaternion(orn)[2]
        ox, oy = np.array(pos[:2]) - self._rot(th) @ self._com_local[:2]
        return ObjectState(float(ox), float(oy), float(th), lin[0], lin[1], ang[2])

    def _measure_tip(self) -> np.ndarray:
        c = self.cid
        if self.cfg.arm:
            return np.array(p.getLinkState(self.robot, self.tip_link, computeForwardKinematics=1,
                                           physicsClientId=c)[4])
        pos, _ = p.getBasePositionAndOrientation(self.robot, physicsClientId=c)
        return np.array(pos) - np.array([0, 0, self.cfg.pusher_length_m / 2])

    def tip_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Measured pusher tip position and velocity (finite difference over the last step), table frame."""
        return self._tip_meas.copy(), self._tip_vel.copy()

    # -- stepping -----------------------------------------------------------------------------------

    def set_tip_target(self, xyz: np.ndarray) -> None:
        """Where the pusher tip must be at the end of the next step (table frame)."""
        self._tip_target = np.asarray(xyz, dtype=float)

    def _ik(self, target: np.ndarray) -> np.ndarray:
        c = self.cid
        q = self.q
        for _ in range(IK_ITERS):
            sol = p.calculateInverseKinematics(self.robot, self.tip_link, list(target), self.orn_down,
                                               maxNumIterations=50, residualThreshold=1e-7, physicsClientId=c)
            q = np.clip(np.array(sol), self.lower, self.upper)
            for j, qq in zip(self.joints, q, strict=True):
                p.resetJointState(self.robot, j, qq, physicsClientId=c)
            pos = p.getLinkState(self.robot, self.tip_link, computeForwardKinematics=1, physicsClientId=c)[4]
            if np.linalg.norm(np.array(pos) - target) < IK_TOL_M:
                break
        return q

    def _set_pusher_kinematic(self, start: np.ndarray, vel: np.ndarray, first: bool = False) -> None:
        """Put the pusher at ``start`` moving with ``vel`` for the coming step."""
        c = self.cid
        if not self.cfg.arm:
            p.resetBasePositionAndOrientation(self.robot, list(start + [0, 0, self.cfg.pusher_length_m / 2]),
                                              [0, 0, 0, 1], physicsClientId=c)
            p.resetBaseVelocity(self.robot, list(vel), [0, 0, 0], physicsClientId=c)
            return
        q_end = self._ik(start + vel * self.dt)
        q_start = self._ik(start) if first or not np.allclose(start, self._tip_prev) else self.q
        qd = (q_end - q_start) / self.dt
        for j, qq, vv in zip(self.joints, q_start, qd, strict=True):
            p.resetJointState(self.robot, j, qq, vv, physicsClientId=c)
        p.setJointMotorControlArray(self.robot, self.joints, p.POSITION_CONTROL, targetPositions=list(q_end),
                                    targetVelocities=list(qd), forces=[500.0] * len(self.joints),
                                    physicsClientId=c)
        self.q = q_end

    def step(self) -> None:
        """One physics step: pusher kinematically from its last target to the new one, own friction."""
        start = self._tip_prev
        vel = (self._tip_target - start) / self.dt
        self._set_pusher_kinematic(start, vel)
        self._tip_prev = self._tip_target.copy()
        if self.body is not None:
            self._apply_friction()
        if self.obstacles is not None:
            self.obstacles.apply_friction()
        p.stepSimulation(physicsClientId=self.cid)
        self.steps += 1
        pos = self._measure_tip()
        self._tip_vel = (pos - self._tip_meas) / self.dt
        self._tip_meas = pos
        self.sim_time = self.steps * self.dt
        if self.obstacles is not None:
            self.obstacles.after_step(self.body, self.sim_time)

    def _apply_friction(self) -> None:
        c = self.cid
        spec = self.spec
        pos, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=c)
        lin, ang = p.getBaseVelocity(self.body, physicsClientId=c)
        th = p.getEulerFromQuaternion(orn)[2]
        com_xy = np.array(pos[:2])
        origin = com_xy - self._rot(th) @ self._com_local[:2]
        pts = support_world(origin, th, spec.support_xy)
        mu = np.full(len(pts), spec.friction.table_mu)
        for patch in spec.patches:
            inside = ((pts[:, 0] >= patch.x[0]) & (pts[:, 0] <= patch.x[1]) & (pts[:, 1] >= patch.y[0])
                      & (pts[:, 1] <= patch.y[1]))
            mu[inside] = patch.mu
        w = friction_wrench(points_xy=pts, weights=spec.support_w, mu=mu, com_xy=com_xy,
                            v_com_xy=np.array(lin[:2]), omega_z=ang[2], mass=spec.mass_kg, izz=self._izz,
                            dt=self.dt, v_reg=spec.friction.v_reg_mps)
        bottom = [pos[0], pos[1], pos[2] - self._com_local[2] * FRICTION_AT_BOTTOM]
        p.applyExternalForce(self.body, -1, [w.force_xy[0], w.force_xy[1], 0.0], bottom, p.WORLD_FRAME,
                             physicsClientId=c)
        p.applyExternalTorque(self.body, -1, [0.0, 0.0, w.torque_z], p.WORLD_FRAME, physicsClientId=c)

    # -- camera -------------------------------------------------------------------------------------

    def _camera_matrices(self, cam: CameraConfig) -> tuple[list[float], list[float]]:
        eye = list(cam.eye_xyz)
        target = [eye[0], eye[1], 0.0]
        view = p.computeViewMatrix(eye, target, list(cam.up_xyz), physicsClientId=self.cid)
        proj = p.computeProjectionMatrixFOV(cam.fov_deg, cam.width / cam.height, self.renderer.near_m(cam),
                                            cam.far_m, physicsClientId=self.cid)
        return view, proj

    def camera_model(self, cam: CameraConfig) -> dict:
        """Intrinsics in OpenCV's pixel convention and the table_from_camera pose (OpenCV axes)."""
        view, _ = self._camera_matrices(cam)
        f = (cam.height / 2) / math.tan(math.radians(cam.fov_deg) / 2)
        cv_from_world = np.diag([1.0, -1.0, -1.0, 1.0]) @ np.array(view).reshape(4, 4).T
        table_from_camera = np.linalg.inv(cv_from_world)
        cx, cy = self.renderer.principal_point(cam)  # TinyRenderer's image is shifted half a pixel
        return {"fx": f, "fy": f, "cx": cx, "cy": cy, "table_from_camera": table_from_camera}

    def place_tag(self) -> list[float]:
        """Move the tag onto the object; returns the EGL renderer's projective-texture matrix for it."""
        spec = self.spec
        st = self.object_state()
        off = self._rot(st.theta) @ np.array(spec.tag.offset_xy_m)
        z = spec.tag_height_m + 0.0005 + 1e-4
        x, y, yaw = st.x + off[0], st.y + off[1], st.theta + spec.tag.yaw_rad
        p.resetBasePositionAndOrientation(self.tag_body, [x, y, z], p.getQuaternionFromEuler([0, 0, yaw]),
                                          physicsClientId=self.cid)
        return raster.tag_texture_matrix(x, y, yaw, spec.tag.plate_m)

    def render(self, cam: CameraConfig) -> np.ndarray:
        """One frame: H x W uint8 (mono8) or H x W x 3 (rgb8)."""
        tag_texture = self.place_tag() if self.body is not None else None
        view, proj = self._camera_matrices(cam)
        img = raster.grab(self.cid, self.renderer, cam, view, proj, tag_texture)
        if cam.encoding == "rgb8":
            return np.ascontiguousarray(img[:, :, :3])
        return cv2.cvtColor(img, cv2.COLOR_RGBA2GRAY)

    def close(self) -> None:
        try:
            raster.close_renderer(self.cid, self.renderer)
        except p.error:
            pass
        try:
            p.disconnect(physicsClientId=self.cid)
        except p.error:
            pass
        self._tmp.cleanup()
