"""Seeded random object specs, for evaluations on objects nobody tuned for (``unopush objects random``).

Object k of seed S draws from its own generator, ``numpy.random.default_rng([S, k])``, so the same seed
gives the same files and a larger count keeps the first objects. The kinds cycle through box,
cylinder, L-shape, T-shape (unions of boxes) and triangular prism (a mesh part whose .obj file is
written next to the spec). The limits follow the built-ins and the scene:

- footprint at most 0.20 m across (B is 0.20 m long and already loses ground at the workspace's edge);
- height 0.035-0.10 m: above the pusher's tip sphere (push height 0.02 m + radius 0.01 m), so the rod
  meets a side, and below the lifted height 0.12 m, so "safe" clears it (C does not);
- a 0.05 m tag (about 40 px across in the top camera) whose black square lies on the top face with >= 5 mm to
  spare (spec.py checks the square);
- centre of mass 10-60 % of the way from the footprint's centroid to a random point of the footprint,
  at 30-60 % of the height; mass 0.1-1.5 kg; table friction 0.15-0.6; pusher friction 0.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from unopush.errors import SpecError

from unopush_sim.spec import load_spec_file

KINDS = ("box", "cylinder", "lshape", "tshape", "prism")
TAG_SIZE_M = 0.05
TAG_MARGIN_M = 0.005
FIRST_TAG_ID = 5           # ids 0-4 are the built-ins'
MAX_TAG_ID = 586
HEIGHT_M = (0.035, 0.10)
MASS_KG = (0.1, 1.5)
TABLE_MU = (0.15, 0.6)
COM_PULL = (0.1, 0.6)      # fraction of the way from the centroid to a random footprint point
COM_HEIGHT = (0.3, 0.6)    # fraction of the object's height


@dataclass(frozen=True)
class RandomObject:
    name: str
    spec: dict
    mesh_obj: str | None = None  # .obj text of a prism's mesh, written as <name>.obj next to the spec


@dataclass(frozen=True)
class _Shape:
    """A footprint drawn in a sketch frame before it is centred: boxes (x0, y0, x1, y1) or a triangle."""

    boxes: tuple[tuple[float, float, float, float], ...] = ()
    triangle: np.ndarray | None = None  # 3 x 2
    tag_xy: tuple[float, float] = (0.0, 0.0)


def _mm(x: float) -> float:
    return round(float(x), 3)


def _r(x: float) -> float:
    return round(float(x), 5)


def _box(rng: np.random.Generator) -> _Shape:
    aspect = rng.uniform(1.0, 3.0)
    short = _mm(rng.uniform(0.06, min(0.10, 0.20 / aspect)))
    long = _mm(short * aspect)
    return _Shape(boxes=((-long / 2, -short / 2, long / 2, short / 2),))


def _cylinder(rng: np.random.Generator) -> _Shape:
    d = _mm(rng.uniform(0.08, 0.16))
    return _Shape(boxes=((-d / 2, -d / 2, d / 2, d / 2),))  # the disc's bounding box (see _parts)


def _lshape(rng: np.random.Generator) -> _Shape:
    """A bar along x and a leg along y from its end; the tag on the corner square."""
    w_bar, w_leg = _mm(rng.uniform(0.06, 0.08)), _mm(rng.uniform(0.06, 0.08))
    l_bar, l_leg = _mm(rng.uniform(0.12, 0.20)), _mm(rng.uniform(0.12, 0.20))
    return _Shape(boxes=((0.0, 0.0, l_bar, w_bar), (0.0, w_bar, w_leg, l_leg)), tag_xy=(w_leg / 2, w_bar / 2))


def _tshape(rng: np.random.Generator) -> _Shape:
    """A bar along x on a stem along -y from its middle; the tag on the bar."""
    w_bar, w_stem = _mm(rng.uniform(0.06, 0.08)), _mm(rng.uniform(0.06, 0.08))
    l_bar, l_stem = _mm(rng.uniform(0.14, 0.20)), _mm(rng.uniform(0.06, 0.12))
    return _Shape(boxes=((-l_bar / 2, 0.0, l_bar / 2, w_bar), (-w_stem / 2, -l_stem, w_stem / 2, 0.0)),
                  tag_xy=(0.0, w_bar / 2))


def _prism(rng: np.random.Generator) -> _Shape:
    """A triangle on a base along x, apex skewed; the tag on the base, where the triangle is widest."""
    base, tip = _mm(rng.uniform(0.14, 0.20)), _mm(rng.uniform(0.12, 0.17))
    apex = _mm(rng.uniform(-0.3, 0.3) * base)
    y_top = TAG_MARGIN_M + TAG_SIZE_M + TAG_MARGIN_M  # the tag square plus its margins, from the base up
    left = -base / 2 + (apex + base / 2) * y_top / tip
    right = base / 2 - (base / 2 - apex) * y_top / tip
    assert right - left >= TAG_SIZE_M + 2 * TAG_MARGIN_M, "the limits above leave room for the tag"
    tri = np.array([[-base / 2, 0.0], [base / 2, 0.0], [apex, tip]])
    return _Shape(triangle=tri, tag_xy=((left + right) / 2, y_top / 2))


def _centroid_and_area(shape: _Shape, kind: str) -> tuple[np.ndarray, float]:
    if shape.triangle is not None:
        t = shape.triangle
        area = 0.5 * abs((t[1, 0] - t[0, 0]) * (t[2, 1] - t[0, 1]) - (t[2, 0] - t[0, 0]) * (t[1, 1] - t[0, 1]))
        return t.mean(axis=0), area
    centres = np.array([[(b[0] + b[2]) / 2, (b[1] + b[3]) / 2] for b in shape.boxes])
    areas = np.array([(b[2] - b[0]) * (b[3] - b[1]) for b in shape.boxes])  # the boxes do not overlap
    return (areas @ centres) / areas.sum(), float(areas.sum()) * (np.pi / 4 if kind == "cylinder" else 1.0)


def _random_point(rng: np.random.Generator, shape: _Shape, kind: str) -> np.ndarray:
    """A point drawn uniformly from the footprint (sketch frame)."""
    if shape.triangle is not None:
        a, b = rng.uniform(0.0, 1.0, 2)
        if a + b > 1:
            a, b = 1 - a, 1 - b
        t = shape.triangle
        return t[0] + a * (t[1] - t[0]) + b * (t[2] - t[0])
    if kind == "cylinder":
        x0, _, x1, _ = shape.boxes[0]
        r, ang = (x1 - x0) / 2 * np.sqrt(rng.uniform(0.0, 1.0)), rng.uniform(0.0, 2 * np.pi)
        return np.array([r * np.cos(ang), r * np.sin(ang)])
    areas = np.array([(b[2] - b[0]) * (b[3] - b[1]) for b in shape.boxes])
    x0, y0, x1, y1 = shape.boxes[rng.choice(len(areas), p=areas / areas.sum())]
    return np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])


def _prism_obj(tri: np.ndarray, height: float, name: str) -> tuple[str, list[float], list[float]]:
    """.obj text of a prism over ``tri`` (centred on its bounding box), its size_m and its centre."""
    lo, hi = tri.min(axis=0), tri.max(axis=0)
    centre = (lo + hi) / 2
    local = tri - centre
    lines = [f"# triangular prism {name} (unopush_sim.random_objects)"]
    for z in (-height / 2, height / 2):
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y in local]
    # counter-clockwise seen from outside: bottom 1-3-2, top 4-5-6, the three sides as two triangles each
    faces = [(1, 3, 2), (4, 5, 6)] + [f for i in range(3) for f in ((i + 1, (i + 1) % 3 + 1, (i + 1) % 3 + 4),
                                                                      (i + 1, (i + 1) % 3 + 4, i + 4))]
    lines += [f"f {a} {b} {c}" for a, b, c in faces]
    return "\n".join(lines) + "\n", [_r(hi[0] - lo[0]), _r(hi[1] - lo[1]), height], [float(c) for c in centre]


def _parts(shape: _Shape, kind: str, height: float, shift: np.ndarray, name: str,
           color: list[float]) -> tuple[list[dict], str | None]:
    if shape.triangle is not None:
        text, size, centre = _prism_obj(shape.triangle, height, name)
        part = {"kind": "mesh", "file": f"{name}.obj", "size_m": size,
                "offset_m": [_r(centre[0] - shift[0]), _r(centre[1] - shift[1]), _r(height / 2)], "color": color}
        return [part], text
    parts = []
    for x0, y0, x1, y1 in shape.boxes:
        offset = [_r((x0 + x1) / 2 - shift[0]), _r((y0 + y1) / 2 - shift[1]), _r(height / 2)]
        if kind == "cylinder":
            parts.append({"kind": "cylinder", "size_m": [_r(x1 - x0), height], "offset_m": offset, "color": color})
        else:
            parts.append({"kind": "box", "size_m": [_r(x1 - x0), _r(y1 - y0), height], "offset_m": offset,
                          "color": color})
    return parts, None


SHAPES = {"box": _box, "cylinder": _cylinder, "lshape": _lshape, "tshape": _tshape, "prism": _prism}


def random_object(seed: int, index: int) -> RandomObject:
    """Object ``index`` of ``seed`` (its kind: KINDS[index % 5])."""
    rng = np.random.default_rng([seed, index])
    kind = KINDS[index % len(KINDS)]
    name = f"rand-s{seed}-{index:03d}-{kind}"
    shape = SHAPES[kind](rng)
    height = _mm(rng.uniform(*HEIGHT_M))
    centroid, area = _centroid_and_area(shape, kind)
    pull = rng.uniform(*COM_PULL)
    com_xy = pull * (_random_point(rng, shape, kind) - centroid)  # object frame: origin at the centroid
    com = [_r(com_xy[0]), _r(com_xy[1]), _r(rng.uniform(*COM_HEIGHT) * height)]
    mass, mu = _mm(rng.uniform(*MASS_KG)), _mm(rng.uniform(*TABLE_MU))
    color = [_mm(c) for c in rng.uniform(0.2, 0.9, 3)] + [1.0]
    parts, mesh = _parts(shape, kind, height, centroid, name, color)
    tag = {"id": FIRST_TAG_ID + index % (MAX_TAG_ID + 1 - FIRST_TAG_ID), "size_m": TAG_SIZE_M,
           "offset_xy_m": [_r(shape.tag_xy[0] - centroid[0]), _r(shape.tag_xy[1] - centroid[1])]}
    spec = {
        "schema": 1, "name": name,
        "description": (f"random {kind} (seed {seed}, #{index}): footprint {area * 1e4:.0f} cm², height {height} m, "
                        f"{mass} kg, table μ {mu}, centre of mass {np.hypot(*com_xy) * 1e3:.0f} mm off the "
                        "footprint's centroid"),
        "parts": parts, "mass_kg": mass, "com_offset_m": com, "friction": {"table_mu": mu, "pusher_mu": 0.0},
        "pressure": {"kind": "com"}, "tag": tag,
    }
    return RandomObject(name=name, spec=spec, mesh_obj=mesh)


def random_objects(seed: int, count: int) -> list[RandomObject]:
    return [random_object(seed, k) for k in range(count)]


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that a reader sees the old file or the whole new one: a temporary
    file in the same folder, fsync, rename, then fsync of the folder (the rename itself)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_objects(objects: list[RandomObject], out_dir: Path) -> list[Path]:
    """Write each object's spec (and mesh, first, so a spec never names a missing file) into
    ``out_dir``; return the spec paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for obj in objects:
        if obj.mesh_obj is not None:
            write_atomic(out_dir / f"{obj.name}.obj", obj.mesh_obj)
        path = out_dir / f"{obj.name}.json"
        write_atomic(path, json.dumps(obj.spec, indent=2, ensure_ascii=False) + "\n")
        paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> int:
    """``unopush objects random --seed S --count K --out DIR``: write K specs, print their paths."""
    ap = argparse.ArgumentParser(prog="unopush objects random",
                                 description="write seeded random object specs (docs/objects.md)")
    ap.add_argument("--seed", type=int, default=0, help="non-negative seed (default 0)")
    ap.add_argument("--count", type=int, default=10, help="number of objects, 1-1000 (default 10)")
    ap.add_argument("--out", type=Path, required=True, help="folder for the specs and meshes")
    a = ap.parse_args(argv)
    if a.seed < 0:
        ap.error("--seed must not be negative")
    if not 1 <= a.count <= 1000:
        ap.error("--count must be in [1, 1000]")
    try:
        paths = write_objects(random_objects(a.seed, a.count), a.out)
        for path in paths:
            load_spec_file(path)  # every written spec must load: a failure here is a generator bug
    except OSError as exc:
        print(f"unopush objects random: cannot write into {a.out}: {exc}", file=sys.stderr)
        return 1
    except SpecError as exc:
        print(f"unopush objects random: generated an invalid spec ({exc})", file=sys.stderr)
        return 1
    for path in paths:
        print(path)
    return 0
