"""Object specs: the JSON description of a pushable object (docs/objects.md), validated into
dataclasses. Every error is a :class:`~unopush.errors.SpecError` naming the offending field."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from unopush.errors import SpecError

from unopush_sim.footprint import hull_contains, part_region, read_obj_vertices, resting_parts, union_contains
from unopush_sim.pressure import DEFAULT_SPACING_M, PressureError, centred_weights, support_points

GRAVITY = 9.81  # m/s^2
MESH_SIZE_TOL_M = 0.001  # a mesh's scaled bounding box must match its part's size_m (and be centred) this well
TAG_FACE_TOL_M = 0.001   # a part's top within this of the tag plane carries the tag
TAG_BORDER_CELLS = 1  # white quiet zone around the 8-cell black square (tag36h11 is 10 cells wide)
TAG_CELLS = 8


@dataclass(frozen=True)
class PartSpec:
    kind: str                       # "box" | "cylinder" | "mesh"
    size_m: tuple[float, float, float]  # box: x y z; cylinder: diameter diameter height; mesh: AABB
    offset_m: tuple[float, float, float]  # centre of the part in the object frame
    yaw_rad: float = 0.0
    mesh_file: str | None = None    # absolute path
    mesh_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    color: tuple[float, float, float, float] = (0.8, 0.3, 0.2, 1.0)
    mesh_vertices: np.ndarray | None = field(default=None, repr=False, compare=False)  # scaled, part frame

    @property
    def bottom_z(self) -> float:
        return self.offset_m[2] - self.size_m[2] / 2

    @property
    def top_z(self) -> float:
        return self.offset_m[2] + self.size_m[2] / 2


@dataclass(frozen=True)
class FrictionSpec:
    table_mu: float = 0.4       # Coulomb coefficient object/table (applied by our own friction model)
    pusher_mu: float = 0.0      # object/pusher contact (Bullet lateral friction of the object)
    v_reg_mps: float = 0.001    # regularisation speed of the Coulomb law
    spinning: float = 0.0       # Bullet spinning friction (keep 0 for isotropy)
    rolling: float = 0.0        # Bullet rolling friction (keep 0 for isotropy)


@dataclass(frozen=True)
class TagSpec:
    id: int
    size_m: float
    offset_xy_m: tuple[float, float] = (0.0, 0.0)
    yaw_rad: float = 0.0
    height_m: float | None = None   # tag plane above the table; default: top of the object

    @property
    def plate_m(self) -> float:
        """Side of the white plate carrying the tag (black square plus one white cell each side)."""
        return self.size_m * (TAG_CELLS + 2 * TAG_BORDER_CELLS) / TAG_CELLS


@dataclass(frozen=True)
class Patch:
    """A rectangle of the table (table frame) with another friction coefficient."""

    x: tuple[float, float]
    y: tuple[float, float]
    mu: float


@dataclass(frozen=True)
class ObjectSpec:
    name: str
    parts: tuple[PartSpec, ...]
    mass_kg: float
    com_offset_m: tuple[float, float, float]   # centre of mass in the object frame
    friction: FrictionSpec
    support_xy: np.ndarray = field(repr=False)   # K x 2 support points in the object frame
    support_w: np.ndarray = field(repr=False)    # K pressure weights, sum 1
    tag: TagSpec = TagSpec(id=0, size_m=0.05)
    patches: tuple[Patch, ...] = ()
    description: str = ""
    source: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def height_m(self) -> float:
        return max(p.top_z for p in self.parts)

    @property
    def tag_height_m(self) -> float:
        return self.tag.height_m if self.tag.height_m is not None else self.height_m


# ---------------------------------------------------------------------------------------------
# validation helpers


def _num(v: Any, where: str, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise SpecError("must be a finite number", where)
    if positive and v <= 0:
        raise SpecError("must be positive", where)
    if nonneg and v < 0:
        raise SpecError("must not be negative", where)
    return float(v)


def _vec(v: Any, n: int, where: str, *, positive: bool = False) -> tuple[float, ...]:
    what = f"must be {n} {'positive ' if positive else ''}numbers"
    if not isinstance(v, list | tuple) or len(v) != n:
        raise SpecError(what, where)
    out = []
    for x in v:
        if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x) or (positive and x <= 0):
            raise SpecError(what, where)
        out.append(float(x))
    return tuple(out)


def _obj(v: Any, where: str, allowed: set[str]) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise SpecError("must be a JSON object", where)
    for k in v:
        if k not in allowed:
            raise SpecError(f"unknown field (allowed: {', '.join(sorted(allowed))})", f"{where}.{k}" if where else k)
    return v


TOP_FIELDS = {"schema", "name", "description", "parts", "mass_kg", "com_offset_m", "friction", "pressure", "tag",
              "patches"}


def parse_spec(data: Any, base_dir: str | Path | None = None) -> ObjectSpec:
    """Validate a spec (a parsed JSON object) into an ObjectSpec, or raise SpecError. A relative mesh
    ``file`` is relative to ``base_dir`` (the spec file's folder; default the working directory)."""
    d = _obj(data, "", TOP_FIELDS)
    if "schema" in d and d["schema"] != 1:
        raise SpecError("unsupported spec schema (this simulator reads 1)", "schema")
    name = d.get("name")
    if not isinstance(name, str) or not name or len(name) > 64 or not all(c.isalnum() or c in "_.-" for c in name):
        raise SpecError("must be a name of 1-64 letters, digits, '_', '.', '-'", "name")
    raw_parts = d.get("parts")
    if not isinstance(raw_parts, list) or not raw_parts:
        raise SpecError("must be a non-empty list", "parts")
    if len(raw_parts) > 32:
        raise SpecError("at most 32 parts", "parts")
    base = Path(base_dir) if base_dir is not None else Path.cwd()
    parts = tuple(_part(p, f"parts[{i}]", base) for i, p in enumerate(raw_parts))
    bottom = min(p.bottom_z for p in parts)
    if abs(bottom) > 1e-6:
        raise SpecError(f"the lowest part must rest on z = 0 of the object frame (lowest bottom is {bottom:.4f})",
                        "parts")
    mass = _num(d.get("mass_kg"), "mass_kg", positive=True)
    if mass > 20:
        raise SpecError("must be at most 20 kg", "mass_kg")
    height = max(p.top_z for p in parts)
    com = _vec(d.get("com_offset_m", [0.0, 0.0, height / 2]), 3, "com_offset_m")
    if not 0 < com[2] < height:
        raise SpecError("z must lie inside the object's height", "com_offset_m")
    fr = _friction(d.get("friction", {}))
    foot = _footprint(parts)
    if not hull_contains(foot, com[:2]):
        raise SpecError(f"the centre of mass ({com[0]:.4f}, {com[1]:.4f}) must lie inside the convex hull of the "
                        "footprint", "com_offset_m")
    support_xy, support_w = _pressure(d.get("pressure", {"kind": "com"}), parts, foot, com)
    tag = _tag(d.get("tag"), parts, height)
    patches = tuple(_patch(p, f"patches[{i}]") for i, p in enumerate(_list(d.get("patches", []), "patches")))
    desc = d.get("description", "")
    if not isinstance(desc, str):
        raise SpecError("must be a string", "description")
    return ObjectSpec(name=name, parts=parts, mass_kg=mass, com_offset_m=com, friction=fr, support_xy=support_xy,
                      support_w=support_w, tag=tag, patches=patches, description=desc, source=dict(d))


def _list(v: Any, where: str) -> list:
    if not isinstance(v, list):
        raise SpecError("must be a list", where)
    return v


def _part(p: Any, where: str, base: Path) -> PartSpec:
    p = _obj(p, where, {"kind", "size_m", "offset_m", "yaw_rad", "file", "scale", "color"})
    kind = p.get("kind")
    if kind not in ("box", "cylinder", "mesh"):
        raise SpecError("must be one of box, cylinder, mesh", f"{where}.kind")
    offset = _vec(p.get("offset_m", [0, 0, 0]), 3, f"{where}.offset_m")
    yaw = _num(p.get("yaw_rad", 0.0), f"{where}.yaw_rad")
    color = _vec(p.get("color", [0.8, 0.3, 0.2, 1.0]), 4, f"{where}.color")
    if not all(0 <= c <= 1 for c in color):
        raise SpecError("must be 4 numbers in [0, 1] (RGBA)", f"{where}.color")
    if kind == "cylinder":
        s = p.get("size_m")
        if isinstance(s, list) and len(s) == 2:  # [diameter, height]
            s = [s[0], s[0], s[1]]
        size = _vec(s, 3, f"{where}.size_m", positive=True)
        if size[0] != size[1]:
            raise SpecError("a cylinder is [diameter, height] (or [d, d, height])", f"{where}.size_m")
    else:
        size = _vec(p.get("size_m"), 3, f"{where}.size_m", positive=True)
    if max(size) > 1.0:
        raise SpecError("each dimension must be at most 1 m", f"{where}.size_m")
    part = PartSpec(kind=kind, size_m=size, offset_m=offset, yaw_rad=yaw, color=color)
    return _mesh(p, where, base, part) if kind == "mesh" else part


def _mesh(p: dict[str, Any], where: str, base: Path, part: PartSpec) -> PartSpec:
    """A mesh part with its file resolved and read; its scaled bounding box must be its size_m,
    centred on the part's origin (offset_m is the centre of the part)."""
    f = p.get("file")
    if not isinstance(f, str) or not (base / f).is_file():
        raise SpecError("must name an existing mesh file (.obj)", f"{where}.file")
    path = (base / f).resolve()
    scale = _vec(p.get("scale", [1, 1, 1]), 3, f"{where}.scale", positive=True)
    try:
        verts = read_obj_vertices(path) * np.array(scale)
    except (OSError, ValueError) as exc:
        raise SpecError(f"not a readable .obj mesh: {exc}", f"{where}.file") from exc
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    misfit = np.abs(hi - lo - np.array(part.size_m)).max(initial=0.0), np.abs(hi + lo).max(initial=0.0) / 2
    if max(misfit) > MESH_SIZE_TOL_M:
        raise SpecError(f"must be the scaled mesh's bounding box, centred on the part origin (the mesh spans "
                        f"{np.round(lo, 4).tolist()} to {np.round(hi, 4).tolist()})", f"{where}.size_m")
    return replace(part, mesh_file=str(path), mesh_scale=scale, mesh_vertices=verts)


def _friction(f: Any) -> FrictionSpec:
    f = _obj(f, "friction", {"table_mu", "pusher_mu", "v_reg_mps", "spinning", "rolling"})
    mu = _num(f.get("table_mu", 0.4), "friction.table_mu", nonneg=True)
    if mu > 2:
        raise SpecError("must be at most 2", "friction.table_mu")
    return FrictionSpec(
        table_mu=mu,
        pusher_mu=_num(f.get("pusher_mu", 0.0), "friction.pusher_mu", nonneg=True),
        v_reg_mps=_num(f.get("v_reg_mps", 0.001), "friction.v_reg_mps", positive=True),
        spinning=_num(f.get("spinning", 0.0), "friction.spinning", nonneg=True),
        rolling=_num(f.get("rolling", 0.0), "friction.rolling", nonneg=True),
    )


def _footprint(parts: tuple[PartSpec, ...]) -> list:
    """The regions of the parts resting on the table (their union is the footprint)."""
    regions = []
    for i in resting_parts(parts):
        r = part_region(parts[i], "bottom")
        if r is None:
            raise SpecError("a mesh part resting on the table needs a flat bottom face (it stands on an edge or a "
                            "point)", f"parts[{i}]")
        regions.append(r)
    return regions


def _pressure(pr: Any, parts: tuple[PartSpec, ...], foot: list,
              com: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    pr = _obj(pr, "pressure", {"kind", "spacing_m", "points", "grid"})
    if "grid" in pr:
        raise SpecError("replaced by pressure.spacing_m (support points per area, default "
                        f"{DEFAULT_SPACING_M} m)", "pressure.grid")
    kind = pr.get("kind", "com")
    if kind not in ("uniform", "com", "points"):
        raise SpecError("must be one of uniform, com, points", "pressure.kind")
    if kind == "points":
        raw = _list(pr.get("points"), "pressure.points")
        if not 1 <= len(raw) <= 2000:
            raise SpecError("must hold 1 to 2000 points", "pressure.points")
        arr = np.array([_vec(q, 3, f"pressure.points[{i}]") for i, q in enumerate(raw)])
        xy, w = arr[:, :2], arr[:, 2]
        if (w < 0).any() or w.sum() <= 0:
            raise SpecError("weights (third number) must be >= 0 with a positive sum", "pressure.points")
        return xy, w / w.sum()
    spacing = pr.get("spacing_m")
    if spacing is not None:
        spacing = _num(spacing, "pressure.spacing_m", positive=True)
        if not 0.001 <= spacing <= 0.05:
            raise SpecError("must be in [0.001, 0.05] m", "pressure.spacing_m")
    try:
        xy = support_points(foot, spacing)
    except PressureError as exc:
        raise SpecError(str(exc), "pressure.spacing_m") from exc
    for i, region in zip(resting_parts(parts), foot, strict=True):
        if not region.contains(xy).any():
            raise SpecError(f"parts[{i}]'s footprint holds no support point at this spacing: use a finer one",
                            "pressure.spacing_m")
    if kind == "uniform":
        return xy, np.full(len(xy), 1.0 / len(xy))
    try:
        return xy, centred_weights(xy, np.array(com[:2]))
    except PressureError as exc:
        raise SpecError(f"the centre of mass lies within half a support spacing of the footprint's edge, outside "
                        f"the convex hull of the support points ({exc}): move it inwards, set a finer "
                        "pressure.spacing_m or give pressure.points", "com_offset_m") from exc


def _tag(t: Any, parts: tuple[PartSpec, ...], height: float) -> TagSpec:
    t = _obj(t, "tag", {"id", "size_m", "offset_xy_m", "yaw_rad", "height_m", "family"})
    tid = t.get("id")
    if isinstance(tid, bool) or not isinstance(tid, int) or not 0 <= tid < 587:
        raise SpecError("must be a tag36h11 id in [0, 586]", "tag.id")
    if t.get("family", "tag36h11") != "tag36h11":
        raise SpecError("only tag36h11 is supported", "tag.family")
    size = _num(t.get("size_m", 0.05), "tag.size_m", positive=True)
    if not 0.01 <= size <= 0.3:
        raise SpecError("must be in [0.01, 0.3] m", "tag.size_m")
    off = _vec(t.get("offset_xy_m", [0.0, 0.0]), 2, "tag.offset_xy_m")
    yaw = _num(t.get("yaw_rad", 0.0), "tag.yaw_rad")
    h = t.get("height_m")
    if h is not None:
        h = _num(h, "tag.height_m", positive=True)
    tag = TagSpec(id=tid, size_m=size, offset_xy_m=off, yaw_rad=yaw, height_m=h)
    _check_tag_on_top(tag, parts, height if h is None else h)
    return tag


def _check_tag_on_top(tag: TagSpec, parts: tuple[PartSpec, ...], plane_z: float) -> None:
    """The tag's black square must lie on the top faces of the parts whose top is the tag plane (the
    white border may overhang: the plate carrying it is drawn anyway)."""
    if not tag_faces(parts, plane_z):
        raise SpecError(f"no part's top face lies at the tag plane z = {plane_z:.4f} m", "tag.height_m")
    if not square_on_faces(tag, parts, plane_z, tag.size_m):
        raise SpecError(f"the tag's black square ({tag.size_m} m at {list(tag.offset_xy_m)}) must lie on the "
                        f"object's top face at z = {plane_z:.4f} m", "tag")


def tag_faces(parts: tuple[PartSpec, ...], plane_z: float) -> list:
    """The top-face regions of the parts whose top is the tag plane (object frame)."""
    faces = [part_region(p, "top") for p in parts if abs(p.top_z - plane_z) <= TAG_FACE_TOL_M]
    return [f for f in faces if f is not None]


def square_on_faces(tag: TagSpec, parts: tuple[PartSpec, ...], plane_z: float, side_m: float) -> bool:
    """Whether a square of ``side_m`` centred and turned like the tag lies on the faces at the tag plane
    (``tag.size_m``: the black square; ``tag.plate_m``: the tag with its white border)."""
    u = np.linspace(-side_m / 2, side_m / 2, 9)
    gx, gy = np.meshgrid(u, u, indexing="ij")
    c, s = math.cos(tag.yaw_rad), math.sin(tag.yaw_rad)
    square = np.stack([gx.ravel(), gy.ravel()], axis=1) @ np.array([[c, s], [-s, c]]) + np.array(tag.offset_xy_m)
    return bool(union_contains(tag_faces(parts, plane_z), square, tol_m=1e-6).all())


def _patch(p: Any, where: str) -> Patch:
    p = _obj(p, where, {"x", "y", "mu"})
    x = _vec(p.get("x"), 2, f"{where}.x")
    y = _vec(p.get("y"), 2, f"{where}.y")
    if x[0] >= x[1] or y[0] >= y[1]:
        raise SpecError("must be [min, max] with min < max", f"{where}.x" if x[0] >= x[1] else f"{where}.y")
    return Patch(x=x, y=y, mu=_num(p.get("mu"), f"{where}.mu", nonneg=True))


# ---------------------------------------------------------------------------------------------
# built-ins and files


def builtin_names() -> list[str]:
    files = resources.files("unopush_sim").joinpath("objects")
    return sorted(f.name[:-5] for f in files.iterdir() if f.name.endswith(".json"))


def builtin_spec_data(name: str) -> dict[str, Any]:
    f = resources.files("unopush_sim").joinpath("objects", f"{name}.json")
    if not f.is_file():
        raise SpecError(f"unknown built-in object {name!r} (built-ins: {', '.join(builtin_names())})", "object")
    return json.loads(f.read_text())


def load_builtin(name: str) -> ObjectSpec:
    return parse_spec(builtin_spec_data(name))


def read_spec_file(path: str | Path) -> dict[str, Any]:
    """The JSON of a spec file with every relative mesh ``file`` made absolute (it is relative to the
    spec file's folder), so the data means the same to a simulator with another working directory."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise SpecError(f"cannot read {path}: {exc.strerror}", "file") from exc
    try:
        data = json.loads(text)
    except ValueError as exc:
        raise SpecError(f"not valid JSON: {exc}", "file") from exc
    folder = Path(path).resolve().parent
    parts = data.get("parts") if isinstance(data, dict) else None
    for part in parts if isinstance(parts, list) else []:
        if isinstance(part, dict) and isinstance(part.get("file"), str) and not Path(part["file"]).is_absolute():
            part["file"] = str(folder / part["file"])
    return data


def load_spec_file(path: str | Path) -> ObjectSpec:
    return parse_spec(read_spec_file(path))


def resolve(name_or_file: str) -> ObjectSpec:
    """A built-in name ("X", "A", ...) or a path to a spec JSON file."""
    if name_or_file in builtin_names():
        return load_builtin(name_or_file)
    if name_or_file.endswith(".json") or Path(name_or_file).is_file():
        return load_spec_file(name_or_file)
    raise SpecError(f"unknown built-in object {name_or_file!r} (built-ins: {', '.join(builtin_names())})", "object")
