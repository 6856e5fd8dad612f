"""Whether the hand holds the bag, by the robot's own senses: the wrist force/torque sensor,
tared with the hand free before the grasp, and the fingers' encoders.

Looking that the bag moved cannot tell a carried bag from one that slid off the ledge and fell
(it moved too). :class:`TareWrist` reads the wrist with the hand free and still, before the
grasp; :class:`VerifyHeld` then checks, after the pull and after the carry, that the hooking
fingers strain their servos against something (closed on nothing, a finger rests at its target
and strains nothing; on the handle's bar the hook closes nearly as far, so where the fingers
stand says little) and, once the bag is lifted, that the wrist carries at least
``min_weight_n`` over the tare (a bag hanging in the hook pulls it down with its weight; the
touch pads read little on it). The threshold is a physical one (below the lightest bag's weight), raised above the
tare's own noise; the bag's mass is never known to the robot."""

from __future__ import annotations

import numpy as np

from flight.control.checks import WristTare, carried_weight, finger_strain
from flight.robot.joints import HAND_JOINTS
from flight.taskforce import ElementEvent, Param, Task, register_task

__all__ = ["SIDES", "TARE_NOISE_FACTOR", "TareWrist", "VerifyHeld", "WristWindow", "finger_joints", "fingers_on",
           "hand_reading", "hooking_fingers", "weight_over_tare"]

SIDES = ("right", "left")
TARE_NOISE_FACTOR = 6.0  # a weight must stand this many tare standard deviations clear of it


def finger_joints(side: str, fingers: list[str]) -> dict[str, tuple[str, ...]]:
    """Each named finger's joints in ``side``'s hand (an empty tuple: no such finger)."""
    prefix = "r_" if side == "right" else "l_"
    return {f: tuple(n for n in HAND_JOINTS[side] if n.startswith(f"{prefix}{f}_")) for f in fingers}


def hooking_fingers(task: Task) -> dict[str, tuple[str, ...]] | None:
    """The joints of the fingers ``task`` names (its ``side`` and ``fingers`` params); None after
    finishing the Task failed when one of them is not in that hand."""
    fingers = finger_joints(task.p["side"], task.p["fingers"])
    unknown = [f for f, names in fingers.items() if not names]
    if unknown:
        task.finish("failed", reason="bad_params", detail=f"no fingers {unknown} in the {task.p['side']} hand")
        return None
    return fingers


def fingers_on(strain: dict[str, float], min_strain_nm: float) -> list[str]:
    """The fingers of ``strain`` (each finger's summed |effort|, N m) that strain on something."""
    return [f for f, nm in strain.items() if nm >= min_strain_nm]


def weight_over_tare(task: Task, force: np.ndarray, side: str | None = None) -> float:
    """The weight (N) the wrist of the ``side`` hand (``task``'s ``side`` param by default)
    reads in ``force`` over its tare (``tare_wrist``'s; without one, the sensor's model tare of
    the hand)."""
    tare = task.services.tares.get(task.p["side"] if side is None else side)
    return carried_weight(force, tare.force if tare is not None else np.zeros(3))


def hand_reading(task: Task, fingers: dict[str, tuple[str, ...]],
                 window: WristWindow) -> tuple[dict[str, float], float, WristTare | None]:
    """What the hand feels now: each finger's strain, the weight the wrist carries over its tare
    (the model's tare without one), and that tare."""
    strain = finger_strain(task.services.robot.joint_state(), fingers)
    return strain, weight_over_tare(task, window.mean()), task.services.tares.get(task.p["side"])


class WristWindow:
    """Wrist force (and torque) samples over a window of mission time that begins ``settle_s``
    from now (for what the hand holds to stop swinging), restarted while the arm moves."""

    def __init__(self, task: Task, side: str, window_s: float, settle_s: float = 0.0) -> None:
        self.task, self.side, self.window_s = task, side, window_s
        self.samples: list[np.ndarray] = []
        self.torques: list[np.ndarray] = []
        self.since = task.now + settle_s

    def sample(self) -> bool:
        """Take one sample; True once the window is full."""
        robot = self.task.services.robot
        if robot.trajectory_status().active:
            self.samples, self.torques, self.since = [], [], self.task.now
            return False
        if self.task.now < self.since:
            return False  # still settling
        wrench = robot.wrist_wrench(self.side)
        self.samples.append(np.asarray(wrench.force, dtype=float))
        self.torques.append(np.asarray(wrench.torque, dtype=float))
        return self.task.now - self.since >= self.window_s and len(self.samples) >= 3

    def mean(self) -> np.ndarray:
        return np.mean(self.samples, axis=0)

    def mean_torque(self) -> np.ndarray:
        return np.mean(self.torques, axis=0)

    def noise(self) -> float:
        """The standard deviation of the vertical force over the window (N)."""
        return float(np.std([f[2] for f in self.samples]))


@register_task("tare_wrist")
class TareWrist(Task):
    """Reads one wrist's force with the hand free and the arm still: what ``verify_held``
    measures a carried weight from (``Services.tares``)."""

    outcomes = ("done", "failed")
    params = (
        Param("side", str, "right", choices=SIDES),
        Param("window_s", float, 0.5, (0.05, 10.0), doc="how long the arm must stand still while the wrist is read"),
        Param("timeout_s", float, 10.0, (0.1, 120.0), doc="fail if the arm has not stood still that long by then"),
    )

    def on_start(self, event: ElementEvent) -> str | None:
        self._window = WristWindow(self, self.p["side"], self.p["window_s"])
        self._deadline = self.now + self.p["timeout_s"]
        return None

    def update(self) -> str | None:
        if not self._window.sample():
            if self.now > self._deadline:
                self.finish("failed", reason="not_still", detail=f"the arm did not stand still {self.p['window_s']:g} s "
                                                                f"within {self.p['timeout_s']:g} s to tare the wrist")
            return None
        tare = WristTare(self._window.mean(), self._window.noise(), self.now, self._window.mean_torque())
        self.services.tares[self.p["side"]] = tare
        self.finish("done", tare_n=[round(float(v), 2) for v in tare.force], noise_n=round(tare.noise, 3))
        return None


@register_task("verify_held")
class VerifyHeld(Task):
    """Checks that a hand holds what it grasped: at least ``min_fingers`` of the hooking fingers
    (``fingers``: the ones that must carry the load, not any finger touching it) strain their
    joints by ``min_strain_nm`` against it, and (``min_weight_n`` > 0, a lifted
    load) the wrist carries that much weight over its tare (``tare_wrist``; without one, over
    the sensor's model tare of the hand, and the payload says so)."""

    outcomes = ("done", "failed")
    params = (
        Param("side", str, "right", choices=SIDES),
        Param("fingers", list, ["index", "middle", "ring", "little"], doc="the fingers that hook"),
        Param("min_strain_nm", float, 0.1, (0.01, 10.0), doc="summed |effort| of a finger's joints that counts"),
        Param("min_fingers", int, 1, (1, 5)),
        Param("min_weight_n", float, 0.0, (0.0, 500.0), doc="0: the grip only (the load rests on something)"),
        Param("settle_s", float, 0.5, (0.0, 10.0), doc="after the motion, for the load to stop swinging"),
        Param("window_s", float, 0.5, (0.05, 10.0)),
    )

    def on_start(self, event: ElementEvent) -> str | None:
        fingers = hooking_fingers(self)
        if fingers is not None:
            self._fingers = fingers
            self._window = WristWindow(self, self.p["side"], self.p["window_s"], self.p["settle_s"])
        return None

    def update(self) -> str | None:
        if not self._window.sample():
            return None
        strain, weight, tare = hand_reading(self, self._fingers, self._window)
        on = fingers_on(strain, self.p["min_strain_nm"])
        need = self.p["min_weight_n"]
        if need > 0 and tare is not None:
            need = max(need, TARE_NOISE_FACTOR * tare.noise)
        strain_nm = {f: round(nm, 2) for f, nm in strain.items()}
        figures = {"weight_n": round(weight, 1), "fingers_on": on, "strain_nm": strain_nm,
                   "tare": "wrist" if tare is not None else "model"}
        problems = []
        if len(on) < self.p["min_fingers"]:
            problems.append(f"{len(on)} of {len(strain)} fingers strain on something ({strain_nm} N m, need "
                            f"{self.p['min_fingers']} at {self.p['min_strain_nm']:g})")
        if need > 0 and weight < need:
            problems.append(f"the wrist carries {weight:.1f} N over its tare (need {need:.1f} N)")
        if problems:
            self.finish("failed", reason="not_held", detail="the hand does not hold it: " + "; ".join(problems), **figures)
        else:
            self.finish("done", **figures)
        return None
