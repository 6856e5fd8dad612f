"""Pictures and poses for the operator: templates drawn over a help request's snapshot, a
nudge in the object's frame turned into the ``adjust`` offset (odom axes), and a click on the
picture turned into a ``place`` pose (a ray from the camera onto the known surfaces).

Everything is computed from what came down with the request (:class:`shared.protocol.CameraView`:
the camera's intrinsics and pose, the templates the robot used) and the rack map the ground
holds too (``ops/map.yaml``); nothing here talks to the robot."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from shared.protocol import CameraView, TemplateView
from shared.rack_map import MAP_FILE, load_rack_map

__all__ = ["GeometryError", "Surface", "load_surfaces", "template_pose", "outline", "nudge_offset",
           "offset_nudge", "click_place", "Placement", "project"]

_NEAR_M = 0.05  # points closer to the camera than this are not drawn
_CIRCLE = 24  # segments of a drawn circle


class GeometryError(ValueError):
    """A click or a view that gives no answer (it hits no surface, there is no picture)."""


@dataclass(frozen=True)
class Surface:
    """A box the ray can hit: the rack's structure, or a template of the scene."""

    name: str
    centre: np.ndarray  # (3,) odom
    rotation: Rotation  # box frame -> odom
    half: np.ndarray  # (3,) half extents


def load_surfaces(path: str | Path = MAP_FILE) -> list[Surface]:
    """The ``boxes`` of the rack map (:mod:`shared.rack_map`; :class:`~shared.rack_map.MapError`
    naming the file and the field) as surfaces a click may land on."""
    return [Surface(b.name, np.asarray(b.position), Rotation.from_euler("xyz", b.rpy_deg, degrees=True),
                    np.asarray(b.size) / 2) for b in load_rack_map(path).boxes]


def _rot(q_wxyz: list[float]) -> Rotation:
    w, x, y, z = q_wxyz
    return Rotation.from_quat([x, y, z, w])


def template_pose(tv: TemplateView, offset: list[float] | None = None) -> tuple[np.ndarray, Rotation] | None:
    """Where the robot plans with the template under ``offset`` (its own by default): the
    placement moved by the offset's translation (odom) and turned about the object's origin."""
    if tv.pose is None:
        return None
    off = tv.offset if offset is None else offset
    turn = Rotation.from_euler("xyz", off[3:], degrees=True)
    return np.asarray(tv.pose[:3]) + np.asarray(off[:3]), turn * _rot(tv.pose[3:])


def project(view: CameraView, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (N, 2) of odom points (N, 3) and whether each is in front of the camera."""
    cam = np.asarray(view.pose[:3])
    local = _rot(view.pose[3:]).inv().apply(np.asarray(points, dtype=float) - cam)
    fx, fy, cx, cy = view.intrinsics
    z = local[:, 2]
    safe = np.where(z > _NEAR_M, z, 1.0)
    return np.stack([fx * local[:, 0] / safe + cx, fy * local[:, 1] / safe + cy], axis=1), z > _NEAR_M


def _shape_lines(kind: str, size: list[float]) -> list[np.ndarray]:
    """Polylines of a primitive in its own frame (MuJoCo's half sizes; a cylinder along z)."""
    ring = np.linspace(0, 2 * math.pi, _CIRCLE + 1)
    if kind == "box":
        h = np.asarray(size[:3])
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
        edges = [(a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1]
        return [corners[[a, b]] for a, b in edges]
    if kind == "cylinder":
        r, half = size[0], size[1] if len(size) > 1 else size[0]
        lines = [np.stack([r * np.cos(ring), r * np.sin(ring), np.full_like(ring, z)], axis=1) for z in (-half, half)]
        for a in (0, math.pi / 2, math.pi, 3 * math.pi / 2):
            lines.append(np.array([[r * math.cos(a), r * math.sin(a), -half], [r * math.cos(a), r * math.sin(a), half]]))
        return lines
    r = size[0]
    zero = np.zeros_like(ring)
    return [np.stack(c, axis=1) for c in ((r * np.cos(ring), r * np.sin(ring), zero),
                                          (r * np.cos(ring), zero, r * np.sin(ring)),
                                          (zero, r * np.cos(ring), r * np.sin(ring)))]


def outline(view: CameraView, tv: TemplateView, offset: list[float] | None = None) -> list[list[list[float]]]:
    """The template's edges on the picture: polylines of [u, v] pixels (parts behind the
    camera left out); empty when the robot has no pose for it."""
    pose = template_pose(tv, offset)
    if pose is None:
        return []
    position, rotation = pose
    out: list[list[list[float]]] = []
    for shape in tv.shapes:
        to_object = _rot(shape.quaternion)
        for line in _shape_lines(shape.kind, shape.size):
            odom = rotation.apply(to_object.apply(line) + np.asarray(shape.position)) + position
            px, ok = project(view, odom)
            run: list[list[float]] = []
            for (u, v), good in zip(px.tolist(), ok.tolist()):
                if good:
                    run.append([round(u, 1), round(v, 1)])
                elif len(run) > 1:
                    out.append(run)
                    run = []
                else:
                    run = []
            if len(run) > 1:
                out.append(run)
    return out


def nudge_offset(tv: TemplateView, nudge: list[float]) -> list[float]:
    """The ``adjust`` offset (dx, dy, dz m in odom; droll, dpitch, dyaw deg about odom axes) of a
    nudge given in the object's own frame (its placement as perception saw it)."""
    if tv.pose is None:
        raise GeometryError(f"the robot has no template of {tv.object} to adjust (place it instead)")
    axes = _rot(tv.pose[3:])
    translation = axes.apply(np.asarray(nudge[:3], dtype=float))
    local = Rotation.from_euler("xyz", nudge[3:], degrees=True)
    turn = axes * local * axes.inv()
    return [float(v) for v in (*translation, *turn.as_euler("xyz", degrees=True))]


def offset_nudge(tv: TemplateView) -> list[float]:
    """The template's current offset as a nudge in the object's frame (the inverse of
    :func:`nudge_offset`), so the controls start where the robot's template is."""
    if tv.pose is None:
        return [0.0] * 6
    axes = _rot(tv.pose[3:])
    translation = axes.inv().apply(np.asarray(tv.offset[:3], dtype=float))
    turn = axes.inv() * Rotation.from_euler("xyz", tv.offset[3:], degrees=True) * axes
    return [float(v) for v in (*translation, *turn.as_euler("xyz", degrees=True))]


def _ray(view: CameraView, u: float, v: float) -> tuple[np.ndarray, np.ndarray]:
    fx, fy, cx, cy = view.intrinsics
    d = _rot(view.pose[3:]).apply([(u - cx) / fx, (v - cy) / fy, 1.0])
    return np.asarray(view.pose[:3], dtype=float), d / np.linalg.norm(d)


def _hit(origin: np.ndarray, direction: np.ndarray, s: Surface) -> tuple[float, np.ndarray] | None:
    """Nearest entry of the ray into the box: distance and the outward normal (odom) of the
    face it enters."""
    o = s.rotation.inv().apply(origin - s.centre)
    d = s.rotation.inv().apply(direction)
    half = s.half
    t_near, t_far, axis = -math.inf, math.inf, -1
    for i in range(3):
        if abs(d[i]) < 1e-12:
            if abs(o[i]) > half[i]:
                return None
            continue
        a, b = (-half[i] - o[i]) / d[i], (half[i] - o[i]) / d[i]
        if min(a, b) > t_near:
            t_near, axis = min(a, b), i
        t_far = min(t_far, max(a, b))
    if t_near > t_far or t_near <= 0 or axis < 0:
        return None
    normal = np.zeros(3)
    normal[axis] = -math.copysign(1.0, d[axis])
    return t_near, s.rotation.apply(normal)


@dataclass(frozen=True)
class Placement:
    object: str
    position: list[float]  # odom, m
    rpy_deg: list[float]  # extrinsic x-y-z, deg
    surface: str  # what the click hit


def _body(tv: TemplateView) -> tuple[np.ndarray, np.ndarray]:
    """The object's body: its largest box (centre and half extents, object frame, taken as
    axis-aligned), the part one sees and clicks; a strap or a handle is not the body."""
    boxes = [b for b in tv.shapes if b.kind == "box"]
    if not boxes:
        raise GeometryError(f"the template of {tv.object} has no box to stand on a surface")
    body = max(boxes, key=lambda b: float(np.prod(b.size)))
    return np.asarray(body.position, dtype=float), np.asarray(body.size, dtype=float)


def click_place(view: CameraView, obj: str, u: float, v: float, surfaces: list[Surface]) -> Placement:
    """The pose of ``obj`` from a click on the centre of its visible face: the object stands
    on the first known surface behind the click (the rack's boxes and the other templates),
    its back on a wall-like face (its +x out of it, +z up) or its bottom on a shelf-like one
    (+z up, +x towards the camera). The ray is met at the object's own front (or top), so a
    thick object is not drawn deeper than the surface it stands on."""
    width, height = view.size
    if not (0 <= u < width and 0 <= v < height):
        raise GeometryError(f"the click ({u:.0f}, {v:.0f}) is outside the {width}x{height} picture")
    target = next((t for t in view.templates if t.object == obj), None)
    if target is None:
        raise GeometryError(f"no template of {obj!r} came with the request "
                            f"(have {', '.join(t.object for t in view.templates) or 'none'})")
    body_at, half = _body(target)
    candidates = list(surfaces)
    for tv in view.templates:
        pose = template_pose(tv)
        if tv.object == obj or pose is None:
            continue
        for shape in tv.shapes:
            if shape.kind == "box":
                candidates.append(Surface(tv.object, pose[1].apply(shape.position) + pose[0],
                                          pose[1] * _rot(shape.quaternion), np.asarray(shape.size)))
    origin, direction = _ray(view, u, v)
    best: tuple[float, np.ndarray, str] | None = None
    for s in candidates:
        hit = _hit(origin, direction, s)
        if hit is not None and (best is None or hit[0] < best[0]):
            best = (hit[0], hit[1], s.name)
    if best is None:
        raise GeometryError(f"the click ({u:.0f}, {v:.0f}) hits no known surface (rack or template): "
                            "click on the object where it stands")
    t, normal, name = best
    up = np.array([0.0, 0.0, 1.0])
    if abs(float(normal @ up)) < 0.7:  # a wall: the object's back on it
        axis, x = 0, normal
        z = up - (up @ x) * x
    else:  # a shelf: the object's bottom on it, facing the camera
        axis, z = 2, normal
        toward = -direction - (-direction @ z) * z
        x = toward / np.linalg.norm(toward)
    z = z / np.linalg.norm(z)
    rotation = Rotation.from_matrix(np.stack([x, np.cross(z, x), z], axis=1))
    # the ray meets the body's front (or top) face: the surface's plane moved out by its depth
    face = body_at.copy()
    face[axis] += half[axis]
    plane_point = origin + t * direction + 2 * half[axis] * normal
    denom = float(direction @ normal)
    if abs(denom) < 1e-9:
        raise GeometryError("the click grazes the surface: click nearer the middle of the object")
    front = origin + direction * float((plane_point - origin) @ normal) / denom
    centre = front - rotation.apply(face)
    return Placement(obj, [round(float(c), 4) for c in centre],
                     [round(float(a), 2) for a in rotation.as_euler("xyz", degrees=True)], name)
