"""A tiny MuJoCo scene for perception tests: a stereo head and textured ArUco markers.

Stands in for nothing of the flight world: it only renders frames whose truth the test knows
(marker and camera poses set here), to measure the chain's error from real rendered pixels.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import cv2
import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from flight.perception.geometry import compose, pose_from_rotation, rotation_of
from flight.robot.interface import CameraFrame, CameraIntrinsics, Pose

W, H = 640, 480
FOVY_DEG = 50.0
BASELINE = 0.098
_OPT_TO_MJ = Rotation.from_euler("x", 180, degrees=True)  # optical (+z view, +y down) -> MuJoCo cam


def marker_png(marker_id: int, family: str = "DICT_4X4_50", px: int = 240, margin_px: int = 60) -> bytes:
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, family))
    img = cv2.aruco.generateImageMarker(dictionary, marker_id, px)
    img = cv2.copyMakeBorder(img, margin_px, margin_px, margin_px, margin_px, cv2.BORDER_CONSTANT, value=255)
    rgb = cv2.cvtColor(img, cv2.COLOR_GRAY2RGB)
    ok, buf = cv2.imencode(".png", rgb)
    assert ok
    return buf.tobytes()


def _quat_str(rot: Rotation) -> str:
    x, y, z, w = rot.as_quat()
    return f"{w} {x} {y} {z}"


class MiniWorld:
    """Markers (id, size) on mocap bodies whose frame is the marker frame; a stereo head."""

    def __init__(self, markers: dict[int, float], head_in_odom: Pose | None = None, margin: float = 0.25, samples: int = 4) -> None:
        self.head = head_in_odom or Pose.identity()  # left optical frame in odom
        assets, textures, bodies = {}, [], []
        for mid, size in markers.items():
            assets[f"m{mid}.png"] = marker_png(mid)
            half = size * (1 + 2 * margin) / 2
            textures.append(
                f'<texture name="t{mid}" type="2d" file="m{mid}.png"/>'
                f'<material name="mat{mid}" texture="t{mid}" emission="0.7" specular="0" shininess="0"/>'
            )
            bodies.append(
                f'<body name="marker{mid}" mocap="true" pos="0 0 -5">'
                f'<geom type="box" pos="0 0 -0.001" size="{half} {half} 0.001" material="mat{mid}" contype="0" conaffinity="0"/></body>'
            )
        cams = []
        for name, dx in (("head_left", 0.0), ("head_right", BASELINE)):
            opt = compose(self.head, Pose(np.array([dx, 0.0, 0.0]), np.array([1.0, 0, 0, 0])))
            cams.append(
                f'<camera name="{name}" pos="{" ".join(map(str, opt.position))}" '
                f'quat="{_quat_str(rotation_of(opt) * _OPT_TO_MJ)}" fovy="{FOVY_DEG}"/>'
            )
        xml = f"""<mujoco><visual><global offwidth="{W}" offheight="{H}"/><quality shadowsize="0" offsamples="{samples}"/>
          <headlight ambient="0.5 0.5 0.5" diffuse="0.4 0.4 0.4"/></visual>
          <asset>{''.join(textures)}</asset>
          <worldbody><light pos="0 0 3" dir="0 0 -1" castshadow="false"/>{''.join(cams)}{''.join(bodies)}</worldbody></mujoco>"""
        self.model = mujoco.MjModel.from_xml_string(xml, assets)
        self.data = mujoco.MjData(self.model)
        self.renderer = mujoco.Renderer(self.model, H, W)
        fy = (H / 2) / np.tan(np.radians(FOVY_DEG) / 2)
        # OpenGL pixel centres sit at i + 0.5, OpenCV's at i: the principal point is (W - 1) / 2
        self.intrinsics = CameraIntrinsics(W, H, fy, fy, (W - 1) / 2, (H - 1) / 2)
        self.baseline = BASELINE

    def set_marker(self, marker_id: int, pose: Pose) -> None:
        b = self.model.body(f"marker{marker_id}").mocapid[0]
        self.data.mocap_pos[b] = pose.position
        self.data.mocap_quat[b] = pose.quaternion

    def hide_marker(self, marker_id: int) -> None:
        self.set_marker(marker_id, Pose(np.array([0.0, 0.0, -5.0]), np.array([1.0, 0, 0, 0])))

    def capture(self, camera: str, stamp: float) -> CameraFrame:
        mujoco.mj_forward(self.model, self.data)
        self.renderer.update_scene(self.data, camera=camera)
        image = self.renderer.render().copy()
        dx = 0.0 if camera == "head_left" else BASELINE
        pose_in_odom = compose(self.head, Pose(np.array([dx, 0.0, 0.0]), np.array([1.0, 0, 0, 0])))
        # base = odom here; the chain must still compose base_in_odom * pose_in_base
        return CameraFrame(camera, image, self.intrinsics, pose_in_odom, Pose.identity(), stamp)


def facing_pose(distance: float, lateral: float = 0.0, vertical: float = 0.0, tilt_deg: tuple = (0, 0, 0)) -> Pose:
    """A marker pose in the left optical frame: ``distance`` ahead, facing the camera, tilted."""
    face = Rotation.from_euler("x", 180, degrees=True)  # marker +z towards the camera, +y up
    rot = face * Rotation.from_euler("xyz", tilt_deg, degrees=True)
    return pose_from_rotation(np.array([lateral, vertical, distance]), rot)
