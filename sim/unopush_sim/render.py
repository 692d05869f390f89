"""The sim camera's rasteriser: PyBullet's EGL plugin (OpenGL through the system's EGL; Mesa's llvmpipe
without a GPU) when it loads, else PyBullet's CPU TinyRenderer. Both draw the same scene from the
same view and projection matrices; this module holds what differs between them: the tag's geometry,
the principal point, the near plane, EGL's projective-texture mode and the plugin's lifetime.

The plugin replaces the client's visual-shape converter, so it must be loaded before the first body
exists (bodies made earlier are invisible to it) and every render must come from the thread that
loaded it (its GL context is current there only); the scene does both in its constructor's thread.
"""

from __future__ import annotations

import importlib.util
import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import cv2
import numpy as np
import pybullet as p
from unopush.errors import ConfigError

from unopush_sim.config import RENDERER_CHOICES, CameraConfig, RendererChoice

log = logging.getLogger("unopush_sim.render")

EGL_PLUGIN_MODULE = "eglRenderer"
# the plugin renders into a fixed 1024 x 768 window and rescales (nearest pixel) anything larger
EGL_MAX_SIZE = (1024, 768)
# EGL's near clipping plane (m from the eye) at least this far: the plugin asks EGL for an 8-bit
# depth buffer (EGL's config order favours the smallest, 16 bits: ~0.2 mm at the table from the
# default 0.05 m, where the tag z-fought the object's top, which the plugin draws inflated by
# Bullet's 1 mm collision margin); from 0.3 m ~0.02 mm. It clips nothing below 0.5 m above the
# table (only a drawn arm, --arm-visible, reaches higher). Pixel positions do not depend on it.
EGL_MIN_NEAR_M = 0.3
# the thin tag plate's top face above its centre (m): the old GEOM_BOX plate was 1 mm thick
TAG_PLATE_HALF_THICKNESS_M = 0.0005

# A unit square facing +z at the plate's top, its UVs spanning the whole tag image; tag_texture_matrix
# reproduces the same mapping from world points (the EGL frame uses that one). Seen from above the tag
# reads as the true tag with its x axis along the body x axis (tests/sim/test_render.py). The texture
# is bound through the .mtl: the plugin's changeVisualShape(textureUniqueId=...) hands PyBullet's
# texture id to the GL renderer as its own texture index (eglRendererVisualShapeConverter.cpp,
# changeShapeTexture), so a texture set that way comes out blank or as another texture.
_QUAD_OBJ = """mtllib {mtl}
usemtl tag
v -0.5 -0.5 {z}
v 0.5 -0.5 {z}
v 0.5 0.5 {z}
v -0.5 0.5 {z}
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
f 1/1/1 2/2/1 3/3/1
f 1/1/1 3/3/1 4/4/1
"""
_QUAD_MTL = "newmtl tag\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nmap_Kd {png}\n"


@dataclass(frozen=True)
class Renderer:
    """The rasteriser a scene's client uses: ``name`` "egl" (``plugin`` is its id) or "tiny"."""

    name: Literal["egl", "tiny"]
    plugin: int = -1

    @property
    def pybullet_renderer(self) -> int:
        return p.ER_BULLET_HARDWARE_OPENGL if self.name == "egl" else p.ER_TINY_RENDERER

    def near_m(self, cam: CameraConfig) -> float:
        return max(cam.near_m, EGL_MIN_NEAR_M) if self.name == "egl" else cam.near_m

    def principal_point(self, cam: CameraConfig) -> tuple[float, float]:
        """(cx, cy) in OpenCV's pixel convention (pixel centres at integers). OpenGL samples pixel
        centres, so EGL's image is centred at (W/2 - 0.5, H/2 - 0.5); TinyRenderer's is shifted
        (+0.5, -0.5) px against that (both measured by tests/sim)."""
        if self.name == "egl":
            return cam.width / 2 - 0.5, cam.height / 2 - 0.5
        return cam.width / 2, cam.height / 2 - 1.0


TINY = Renderer("tiny")


def _egl_plugin_path() -> str | None:
    found = importlib.util.find_spec(EGL_PLUGIN_MODULE)
    return found.origin if found is not None else None


def open_renderer(cid: int, choice: RendererChoice, cam: CameraConfig) -> Renderer:
    """Load the EGL plugin into client ``cid`` (before any body exists) unless ``choice`` is "tiny".
    "auto" falls back to the TinyRenderer with one log line; "egl" raises ConfigError instead."""
    if choice not in RENDERER_CHOICES:
        raise ConfigError(f"renderer must be one of {', '.join(RENDERER_CHOICES)}, not {choice!r}")
    if choice == "tiny":
        return TINY
    egl, why = _load_egl(cid, cam)
    if egl is not None:
        return egl
    if choice == "egl":
        raise ConfigError(f"renderer egl: {why}")
    log.warning("EGL renderer unavailable (%s): rendering with PyBullet's TinyRenderer", why)
    return TINY


def _load_egl(cid: int, cam: CameraConfig) -> tuple[Renderer | None, str]:
    """The loaded EGL renderer, or None and why there is none."""
    if cam.width > EGL_MAX_SIZE[0] or cam.height > EGL_MAX_SIZE[1]:
        return None, f"{cam.width} x {cam.height} exceeds the plugin's {EGL_MAX_SIZE[0]} x {EGL_MAX_SIZE[1]} window"
    path = _egl_plugin_path()
    if path is None:
        return None, f"this PyBullet has no {EGL_PLUGIN_MODULE} module"
    plugin = p.loadPlugin(path, "_eglRendererPlugin", physicsClientId=cid)
    if plugin < 0:
        return None, "the plugin did not load (no EGL display?)"
    return Renderer("egl", plugin), ""


def close_renderer(cid: int, renderer: Renderer) -> None:
    """Unload the plugin (its GL context and Mesa's worker threads go with it)."""
    if renderer.plugin >= 0:
        p.unloadPlugin(renderer.plugin, physicsClientId=cid)


def tag_texture_matrix(x: float, y: float, yaw: float, plate_m: float) -> list[float]:
    """The projective-texture matrix (column-major) that maps a world point of the tag quad centred at
    (x, y) with yaw ``yaw`` to its (u, v): the quad's own UV mapping (write_tag_quad), affine, w = 1."""
    c, s = math.cos(yaw), math.sin(yaw)
    m = np.array([[c / plate_m, s / plate_m, 0.0, 0.5 - (c * x + s * y) / plate_m],
                  [-s / plate_m, c / plate_m, 0.0, 0.5 - (-s * x + c * y) / plate_m],
                  [0.0, 0.0, 0.0, 0.0],
                  [0.0, 0.0, 0.0, 1.0]])
    return [float(v) for v in m.T.ravel()]


_IDENTITY = [float(v) for v in np.eye(4).ravel()]


def grab(cid: int, renderer: Renderer, cam: CameraConfig, view: list[float], proj: list[float],
         tag_texture: list[float] | None = None) -> np.ndarray:
    """One RGBA frame, H x W x 4 uint8. EGL renders in its projective-texture mode: one pass, where
    its default mode first draws a 4096 x 4096 shadow map (~13 ms of a 34 ms frame here); every
    texture is then looked up through ``tag_texture`` (tag_texture_matrix) instead of the UVs, and the
    tag is the scene's only textured shape (untextured ones sample a white texel anywhere)."""
    if renderer.name != "egl":
        _, _, rgba, _, _ = p.getCameraImage(cam.width, cam.height, view, proj, shadow=0,
                                            renderer=renderer.pybullet_renderer, flags=p.ER_NO_SEGMENTATION_MASK,
                                            physicsClientId=cid)
    else:
        _, _, rgba, _, _ = p.getCameraImage(cam.width, cam.height, view, proj, shadow=0,
                                            renderer=renderer.pybullet_renderer,
                                            flags=p.ER_NO_SEGMENTATION_MASK | p.ER_USE_PROJECTIVE_TEXTURE,
                                            projectiveTextureView=_IDENTITY,
                                            projectiveTextureProj=tag_texture or _IDENTITY, physicsClientId=cid)
    return np.asarray(rgba, dtype=np.uint8).reshape(cam.height, cam.width, 4)


def write_tag_quad(folder: Path, tag_id: int, tag_image: np.ndarray) -> Path:
    """The .obj (with its .mtl and .png) of a unit tag quad for ``tag_id``; scale it by the plate size."""
    stem = f"tag36h11_{tag_id}_quad"
    obj = folder / f"{stem}.obj"
    if not obj.exists():
        cv2.imwrite(str(folder / f"{stem}.png"), tag_image)
        (folder / f"{stem}.mtl").write_text(_QUAD_MTL.format(png=f"{stem}.png"))
        obj.write_text(_QUAD_OBJ.format(mtl=f"{stem}.mtl", z=TAG_PLATE_HALF_THICKNESS_M))
    return obj


def tag_quad_visual(cid: int, obj: Path, plate_m: float) -> int:
    """The visual shape of a ``plate_m`` wide tag quad (no specular highlight on the tag)."""
    return p.createVisualShape(p.GEOM_MESH, fileName=str(obj), meshScale=[plate_m, plate_m, 1.0],
                               rgbaColor=[1, 1, 1, 1], specularColor=[0, 0, 0], physicsClientId=cid)
