"""Object specs: the JSON description of a pushable object (docs/objects.md), validated into
dataclasses. Every error is a :class:`~unopush.errors.SpecError` naming the offending field."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from unopush.errors import SpecError

GRAVITY = 9.81  # m/s^2
DEFAULT_GRID = 7  # support points per side of a part's footprint
TAG_BORDER_CELLS = 1  # white quiet zone around the 8-cell black square (tag36h11 is 10 cells wide)
TAG_CELLS = 8


@dataclass(frozen=True)
class PartSpec:
    kind: str                       # "box" | "cylinder" | "mesh"
    size_m: tuple[float, float, float]  # box: x y z; cylinder: diameter diameter height; mesh: AABB
    offset_m: tuple[float, float, float]  # centre of the part in the object frame
    yaw_rad: float = 0.0
    mesh_file: str | None = None
    mesh_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    color: tuple[float, float, float, float] = (0.8, 0.3, 0.2, 1.0)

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


def parse_spec(data: Any) -> ObjectSpec:
    """Validate a spec (a parsed JSON object) into an ObjectSpec, or raise SpecError."""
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
    parts = tuple(_part(p, f"parts[{i}]") for i, p in enumerate(raw_parts))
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
    foot = footprint_grid(parts, DEFAULT_GRID)
    if len(foot) == 0:
        raise SpecError("no part rests on the table", "parts")
    lo, hi = foot.min(axis=0), foot.max(axis=0)
    if not ((lo <= np.array(com[:2])) & (np.array(com[:2]) <= hi)).all():
        raise SpecError("the centre of mass must lie over the footprint", "com_offset_m")
    support_xy, support_w = _pressure(d.get("pressure", {"kind": "com"}), parts, com)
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


def _part(p: Any, where: str) -> PartSpec:
    p = _obj(p, where, {"kind", "size_m", "offset_m", "yaw_rad", "file", "scale", "color"})
    kind = p.get("kind")
    if kind not in ("box", "cylinder", "mesh"):
        raise SpecError("must be one of box, cylinder, mesh", f"{where}.kind")
    offset = _vec(p.get("offset_m", [0, 0, 0]), 3, f"{where}.offset_m")
    yaw = _num(p.get("yaw_rad", 0.0), f"{where}.yaw_rad")
    color = _vec(p.get("color", [0.8, 0.3, 0.2, 1.0]), 4, f"{where}.color")
    if not all(0 <= c <= 1 for c in color):
        raise SpecError("must be 4 numbers in [0, 1] (RGBA)", f"{where}.color")
    mesh_file, scale = None, (1.0, 1.0, 1.0)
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
    if kind == "mesh":
        f = p.get("file")
        if not isinstance(f, str) or not Path(f).is_file():
            raise SpecError("must name an existing mesh file (.obj)", f"{where}.file")
        mesh_file = f
        scale = _vec(p.get("scale", [1, 1, 1]), 3, f"{where}.scale", positive=True)
    return PartSpec(kind=kind, size_m=size, offset_m=offset, yaw_rad=yaw, mesh_file=mesh_file, mesh_scale=scale,
                    color=color)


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


def footprint_grid(parts: tuple[PartSpec, ...], n: int) -> np.ndarray:
    """n x n support points over the footprint of every part resting on the table (object frame)."""
    pts = []
    for p in parts:
        if abs(p.bottom_z) > 1e-6:
            continue
        hx, hy = p.size_m[0] / 2, p.size_m[1] / 2
        u = (np.arange(n) + 0.5) / n * 2 - 1  # cell centres in (-1, 1)
        gx, gy = np.meshgrid(u * hx, u * hy, indexing="ij")
        local = np.stack([gx.ravel(), gy.ravel()], axis=1)
        if p.kind == "cylinder":
            local = local[(local[:, 0] / hx) ** 2 + (local[:, 1] / hy) ** 2 <= 1.0 + 1e-9]
        c, s = math.cos(p.yaw_rad), math.sin(p.yaw_rad)
        rot = np.array([[c, -s], [s, c]])
        pts.append(local @ rot.T + np.array(p.offset_m[:2]))
    return np.concatenate(pts, axis=0)


def _pressure(pr: Any, parts: tuple[PartSpec, ...], com: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    pr = _obj(pr, "pressure", {"kind", "grid", "points"})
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
    grid = pr.get("grid", DEFAULT_GRID)
    if isinstance(grid, bool) or not isinstance(grid, int) or not 2 <= grid <= 25:
        raise SpecError("must be an integer in [2, 25]", "pressure.grid")
    xy = footprint_grid(parts, grid)
    if len(xy) == 0:
        raise SpecError("no part rests on the table", "parts")
    w = np.full(len(xy), 1.0 / len(xy))
    if kind == "com":
        # linear pressure whose centre is the centre of mass: w_i = (1 + g.(r_i - r0)) / K
        r0 = xy.mean(axis=0)
        d = xy - r0
        s_mat = d.T @ d / len(xy)
        target = np.array(com[:2]) - r0
        if np.linalg.norm(target) > 1e-9:
            g = np.linalg.solve(s_mat, target)
            w = (1 + d @ g) / len(xy)
            if (w < -1e-12).any():
                raise SpecError("centre of mass too far off the footprint centre for a linear pressure; "
                                "give pressure.points", "com_offset_m")
            w = np.clip(w, 0, None)
            w = w / w.sum()
    return xy, w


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
    return TagSpec(id=tid, size_m=size, offset_xy_m=off, yaw_rad=yaw, height_m=h)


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


def load_spec_file(path: str | Path) -> ObjectSpec:
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise SpecError(f"cannot read {path}: {exc.strerror}", "file") from exc
    try:
        data = json.loads(text)
    except ValueError as exc:
        raise SpecError(f"not valid JSON: {exc}", "file") from exc
    return parse_spec(data)


def resolve(name_or_file: str) -> ObjectSpec:
    """A built-in name ("X", "A", ...) or a path to a spec JSON file."""
    if name_or_file in builtin_names():
        return load_builtin(name_or_file)
    if name_or_file.endswith(".json") or Path(name_or_file).is_file():
        return load_spec_file(name_or_file)
    raise SpecError(f"unknown built-in object {name_or_file!r} (built-ins: {', '.join(builtin_names())})", "object")
