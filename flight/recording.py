"""The flight side's rerun recording: what the robot saw, believed, planned and did.

Everything logged here is the autonomy's own view (camera frames, detections, filtered
poses, templates, plans, the robot's geometry posed by its own joint encoders, block states,
events, help requests), never the simulator's ground truth, so a reviewer sees exactly what
the robot knew when it acted."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import cv2
import mujoco
import numpy as np
import rerun as rr

from flight.geometry import compose
from flight.robot.interface import CameraFrame, JointState, Pose, Side, Wrench
from shared.recording import BLOCK_TREE, WRIST_FORCE, Recording
from shared.states import ElementState

__all__ = ["FlightRecorder"]

_STATE_COLOURS = {
    "IDLE": (150, 150, 150), "RUNNING": (60, 140, 255), "SUCCEEDED": (40, 180, 80),
    "FAILED": (220, 50, 50), "PAUSED": (240, 180, 0), "WAITING_OPERATOR": (255, 120, 0),
    "ABORTED": (120, 0, 0), "SKIPPED": (110, 110, 180),
}


_SIDES: tuple[Side, ...] = ("right", "left")
_SHAPES: dict[str, tuple[Any, dict[str, str]]] = {  # a body's geoms of one kind, drawn as one batch
    "boxes": (rr.Boxes3D, {"fill_mode": "solid"}), "capsules": (rr.Capsules3D, {}),
    "cylinders": (rr.Cylinders3D, {}), "ellipsoids": (rr.Ellipsoids3D, {"fill_mode": "solid"}),
}


def _xyzw(q_wxyz: Sequence[float]) -> rr.Quaternion:
    w, x, y, z = (float(v) for v in q_wxyz)
    return rr.Quaternion(xyzw=[x, y, z, w])


def _transform(pose: Pose) -> rr.Transform3D:
    return rr.Transform3D(translation=np.asarray(pose.position, dtype=float), quaternion=_xyzw(pose.quaternion))


class FlightRecorder:
    """Writes ``flight.rrd`` in the run folder on the mission timeline.

    ``robot_model`` is the robot-only model (``flight.robot.sim.model.robot_mjcf``): the same
    kinematics the robot's own planner uses, posed from joint encoders."""

    def __init__(self, run_dir: str | Path, run_id: str, robot_model: mujoco.MjModel,
                 *, camera_period: float = 1.0, state_period: float = 0.1, state_batch: int = 10,
                 jpeg_quality: int = 70) -> None:
        self.file = Path(run_dir) / "flight.rrd"
        self.rec = Recording(run_id, self.file)
        self.model = robot_model
        self.data = mujoco.MjData(robot_model)
        self.camera_period = camera_period
        self.state_period = state_period
        self.jpeg_quality = jpeg_quality
        self._last_camera: dict[str, float] = {}
        self._last_state = -np.inf
        self.state_batch = state_batch  # body poses are sent this many samples at a time
        self._state_times: list[float] = []
        self._state_poses: list[tuple[np.ndarray, np.ndarray]] = []  # per sample: xpos, xquat (wxyz) of every body
        self._forces: dict[str, list[float]] = {side: [] for side in _SIDES}  # per sample: |F| at each wrist
        self._qadr = {robot_model.joint(j).name: int(robot_model.jnt_qposadr[j]) for j in range(robot_model.njnt)}
        self._bodies = [b for b in range(1, robot_model.nbody) if self._body_geoms(b)]
        self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self._log_robot_geometry()

    # ---------------------------------------------------------------- robot
    def _body_geoms(self, body: int) -> list[int]:
        m = self.model
        return [g for g in range(m.ngeom) if m.geom_bodyid[g] == body and m.geom_group[g] < 3]

    def _entity(self, body: int) -> str:
        return f"world/robot/{self.model.body(body).name or f'body{body}'}"

    def _log_robot_geometry(self) -> None:
        """Each body's geoms, one batch per shape (an entity per body and shape, not per geom:
        rerun's viewer takes each entity on its own, and a few dozen open far faster than hundreds)."""
        m = self.model
        for b in self._bodies:
            batches: dict[str, dict[str, list[Any]]] = {}
            for g in self._body_geoms(b):
                size = m.geom_size[g]
                kind = int(m.geom_type[g])  # a numpy int is never `in` a tuple of mujoco's enum members
                centre = m.geom_pos[g].astype(float)
                if kind == mujoco.mjtGeom.mjGEOM_BOX:
                    shape, fields = "boxes", {"half_sizes": size, "centers": centre}
                elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
                    # rerun's capsules run along their local +z from their origin
                    axis = np.empty(9)
                    mujoco.mju_quat2Mat(axis, m.geom_quat[g])
                    start = centre - axis.reshape(3, 3)[:, 2] * size[1]
                    shape, fields = "capsules", {"lengths": 2 * size[1], "radii": size[0], "translations": start}
                elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
                    shape, fields = "cylinders", {"lengths": 2 * size[1], "radii": size[0], "centers": centre}
                elif kind in (mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_ELLIPSOID):
                    half = [size[0]] * 3 if kind == mujoco.mjtGeom.mjGEOM_SPHERE else size
                    shape, fields = "ellipsoids", {"half_sizes": half, "centers": centre}
                else:
                    continue
                fields |= {"quaternions": _xyzw(m.geom_quat[g]),
                           "colors": (np.clip(m.geom_rgba[g], 0, 1) * 255).astype(np.uint8)}
                for key, value in fields.items():
                    batches.setdefault(shape, {}).setdefault(key, []).append(value)
            for shape, batch in batches.items():
                archetype, solid = _SHAPES[shape]
                self.rec.log(f"{self._entity(b)}/{shape}", archetype(**batch, **solid), static=True)

    def robot_state(self, state: JointState, *, force: bool = False,
                    wrench: Callable[[Side], Wrench] | None = None) -> None:
        """Pose every robot body from the encoders (at most every ``state_period`` s), sent in
        batches of ``state_batch`` samples (one rerun call per body and batch, not per sample);
        with ``wrench``, the wrists' force magnitudes (N) read at the same samples."""
        if not force and state.stamp - self._last_state < self.state_period:
            return
        self._last_state = state.stamp
        if wrench is not None:
            for side in _SIDES:
                self._forces[side].append(float(np.linalg.norm(wrench(side).force)))
        for name, q in zip(state.names, state.position):
            adr = self._qadr.get(name)
            if adr is not None:
                self.data.qpos[adr] = q
        mujoco.mj_kinematics(self.model, self.data)
        self._state_times.append(float(state.stamp))
        self._state_poses.append((self.data.xpos[self._bodies].copy(), self.data.xquat[self._bodies].copy()))
        if force or len(self._state_times) >= self.state_batch:
            self._flush_state()

    def _flush_state(self) -> None:
        if not self._state_times:
            return
        xpos = np.stack([p for p, _ in self._state_poses])  # (samples, bodies, 3)
        xyzw = np.stack([q for _, q in self._state_poses])[..., [1, 2, 3, 0]]
        for i, b in enumerate(self._bodies):
            self.rec.columns(self._entity(b), self._state_times,
                             rr.Transform3D.columns(translation=xpos[:, i], quaternion=xyzw[:, i]))
        for side, forces in self._forces.items():
            if len(forces) == len(self._state_times):
                self.rec.columns(f"{WRIST_FORCE}/{side}", self._state_times, rr.Scalars.columns(scalars=forces))
            forces.clear()
        self._state_times, self._state_poses = [], []

    # ---------------------------------------------------------------- perception
    def camera(self, frame: CameraFrame) -> None:
        """A JPEG of the frame with its pinhole, at most every ``camera_period`` s per camera."""
        if frame.stamp - self._last_camera.get(frame.camera, -np.inf) < self.camera_period:
            return
        self._last_camera[frame.camera] = frame.stamp
        ok, jpeg = cv2.imencode(".jpg", cv2.cvtColor(frame.image, cv2.COLOR_RGB2BGR),
                                [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
        if not ok:
            return
        entity = f"world/cameras/{frame.camera}"
        k = frame.intrinsics
        self.rec.at(frame.stamp)
        self.rec.log(entity, _transform(compose(frame.base_in_odom, frame.pose_in_base)))
        self.rec.log(entity, rr.Pinhole(focal_length=[k.fx, k.fy], principal_point=[k.cx, k.cy],
                                        width=k.width, height=k.height, camera_xyz=rr.ViewCoordinates.RDF,
                                        image_plane_distance=0.15))
        self.rec.log(f"{entity}/image", rr.EncodedImage(contents=jpeg.tobytes(), media_type="image/jpeg"))

    def markers(self, stamp: float, detections: Iterable[Any]) -> None:
        """Marker detections (id and pose in odom) as labelled points with axes."""
        dets = list(detections)
        self.rec.at(stamp)
        self.rec.log("world/markers", rr.Points3D([d.pose.position for d in dets] or np.zeros((0, 3)),
                                                  labels=[f"marker {d.id}" for d in dets], radii=0.006,
                                                  colors=[(255, 0, 255)] * len(dets)))

    def object_pose(self, name: str, pose: Pose, stamp: float) -> None:
        self.rec.at(stamp)
        self.rec.log(f"world/objects/{name}", _transform(pose))
        self.rec.log(f"world/objects/{name}", rr.TransformAxes3D(0.08))

    def template(self, name: str, pose: Pose, shapes: Iterable[tuple[np.ndarray, Pose]], stamp: float) -> None:
        """A template instance: its collision boxes ((half sizes, pose in object frame)) at ``pose``
        (drawn in the 3D view and, through each camera's pinhole, over the head cameras' images)."""
        shapes = list(shapes)
        self.rec.at(stamp)
        self.rec.log(f"world/templates/{name}", _transform(pose))
        self.rec.log(f"world/templates/{name}", rr.TransformAxes3D(0.05))
        if not shapes:
            return
        self.rec.log(f"world/templates/{name}/geometry",
                     rr.Boxes3D(half_sizes=[h for h, _ in shapes], centers=[p.position for _, p in shapes],
                                quaternions=[_xyzw(p.quaternion) for _, p in shapes],
                                colors=[(0, 200, 255, 90)] * len(shapes)))

    def template_removed(self, name: str, stamp: float) -> None:
        self.rec.at(stamp)
        self.rec.log(f"world/templates/{name}", rr.Clear(recursive=True))

    def path(self, name: str, points: np.ndarray, stamp: float) -> None:
        """A planned end-effector path (N, 3) in odom."""
        self.rec.at(stamp)
        self.rec.log(f"world/plans/{name}", rr.LineStrips3D([np.asarray(points, dtype=float)], radii=0.003,
                                                           colors=[(255, 200, 0)]))

    def plan(self, step: str, plan: Any, kinematics: Any, state: JointState) -> None:
        """A plan's end-effector path, by the planner's own kinematics from the current joints."""
        joints = dict(zip(state.names, state.position))
        points = []
        for seg in plan.segments:
            names = seg.trajectory.joint_names
            rows = seg.trajectory.positions
            for row in rows[:: max(1, len(rows) // 20)]:
                joints.update(zip(names, row))
                q = kinematics.q_from(tuple(joints), np.fromiter(joints.values(), dtype=float))
                points.append(kinematics.site_pose(q, seg.waypoint.site).position)
        if points:
            self.path(step, np.array(points), state.stamp)

    # ---------------------------------------------------------------- commanding
    def block_graph(self, stamp: float, graph: dict[str, list[dict[str, Any]]]) -> None:
        """The block tree laid out as a tree (the graph's outline positions, containment edges),
        coloured by element state, the running step drawn larger."""
        nodes, edges = graph["nodes"], graph["edges"]
        self.rec.at(stamp)
        self.rec.log(BLOCK_TREE, rr.GraphNodes(
            [n["id"] for n in nodes], labels=[n.get("label", n["id"]) for n in nodes],
            positions=[n["position"] for n in nodes], radii=[8.0 if n.get("step") else 4.0 for n in nodes],
            colors=[_STATE_COLOURS.get(ElementState(int(n.get("state", 0))).name, (150, 150, 150)) for n in nodes]))
        self.rec.log(BLOCK_TREE, rr.GraphEdges([[e["src"], e["dst"]] for e in edges if e["kind"] == "contains"],
                                               graph_type="directed"))

    def event(self, stamp: float, text: str, *, level: str = "INFO", data: dict[str, Any] | None = None) -> None:
        self.rec.at(stamp).text("taskforce/events", text, level=level, data=data)

    def help_request(self, stamp: float, text: str, data: dict[str, Any]) -> None:
        self.rec.at(stamp).text("taskforce/help", text, level="WARN", data=data)

    def close(self) -> None:
        self._flush_state()
        self.rec.close()
