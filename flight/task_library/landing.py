"""Lowering a held bag until it rests on the shelf, found by the wrist, not by the bag's size.

A bag hanging in the hook has its lowest corner as far under the palm as the bag is tall: a
single CTB's back-bottom corner lands on the shelf a little above a palm ~0.54 m over it, and
the last centimetres press it onto that corner, turning it ~15 deg towards its bottom (let go
unturned, it falls onto its back); a half CTB's corner lands ~0.18 m lower. The robot cannot
tell the two apart by their markers (a half bag carries them where a single one does, by its
handle), so it lowers to the first height whatever the wrist says, then on by short steps
while the wrist still carries the bag's weight as it did hanging free; once a share of that
weight has gone (the corner takes it), in a step's motion or after it, the bag rests and the
hand stays. Lower still, a bag on its corner is a strut between the hand and the shelf and jams.

Tipped onto its bottom and let go, a heavy bag may fall onto the open fingers and rest there,
half turned: the open hand then follows it down by short steps until the wrist no longer
carries it; or the opened fingers still reach down through the gap between its handle's bar
and its face, and it leans on them: the open hand then rises by short steps until they are
out of the gap. The weight is the wrist's over its tare
(:class:`~flight.task_library.holding.TareWrist`); the bag's mass and size are never known."""

from __future__ import annotations

import numpy as np

from flight.affordance.template import Tolerance
from flight.control.checks import finger_strain
from flight.control.executor import Execution
from flight.robot.interface import HandPreset, Pose
from flight.task_library.holding import SIDES, WristWindow, fingers_on, hooking_fingers, weight_over_tare
from flight.task_library.rack_frames import slot_frame
from flight.taskforce import ElementEvent, Param, Task, register_task

__all__ = ["LetGoOntoShelf", "LowerUntilRest", "rests"]


def rests(hanging_n: float, now_n: float, share: float) -> bool:
    """Whether a bag that weighed ``hanging_n`` on the wrist hanging free and weighs ``now_n``
    now has put at least ``share`` of its weight on something else."""
    return now_n <= (1.0 - share) * hanging_n


# the hand's lines (hand_line) and the wrist read after each (WristWindow), as both Tasks move
MOVE_AND_READ = (
    Param("force_max", float, 150.0, (1.0, 400.0), doc="N at the wrist: more stops a move"),
    Param("tolerance_m", float, 0.04, (0.001, 0.2)),
    Param("tolerance_deg", float, 20.0, (0.1, 45.0)),
    Param("settle_s", float, 0.5, (0.0, 5.0), doc="after each move, for the bag to come to rest"),
    Param("window_s", float, 0.3, (0.05, 5.0), doc="the wrist is read over this window, the arm still"),
)


def palm_pose(task: Task) -> Pose:
    """Where the Task's ``side`` palm is now, from the encoders."""
    s = task.services
    return s.planner.site_pose(task.p["side"], s.robot.joint_state())


def hand_line(task: Task, position: np.ndarray, hand: HandPreset = HandPreset.POWER) -> Execution:
    """The Task's ``side`` hand moved in a straight line to ``position`` (odom), its orientation
    kept and its fingers as ``hand`` says, touching what it holds or let go (``holding``), the
    move stopped past ``force_max`` at the wrist (the Task's params)."""
    s, p = task.services, task.p
    goal = Pose(np.asarray(position, dtype=float), palm_pose(task).quaternion)
    plan = s.planner.plan_hand_line(p["side"], goal, s.robot.joint_state(), holding=p["holding"],
                                    force_max=p["force_max"], stamp=task.now,
                                    tolerance=Tolerance(p["tolerance_m"], np.deg2rad(p["tolerance_deg"])), hand=hand)
    return Execution(s.robot, s.planner.kin, plan, s.clock)


class LinesThenReads(Task):
    """A Task that moves the hand by short lines and reads the wrist, the arm still, after each
    (``_run``: the line moving now; ``_window``: the reading), a line stopped early where
    ``_stop_now`` says, in its motion."""

    def _begin(self, settle_s: float) -> None:
        self._run: Execution | None = None
        self._stops = 0
        self._window = WristWindow(self, self.p["side"], self.p["window_s"], settle_s)

    def update(self) -> str | None:
        if self._run is not None and not self._line_done():
            return None
        if self._window.sample():
            self._on_reading(self._window.mean())
        return None

    def _on_reading(self, force: np.ndarray) -> None:
        """The wrist, read still after a line (or at the start): finish, or start the next line."""
        raise NotImplementedError

    def _stop_now(self) -> bool:
        """Whether the line moving now should stop here (read each tick of its motion)."""
        return False

    def _line_done(self) -> bool | None:
        """Steps the running line: None while it runs; False when it failed (the Task is
        finished); True once it ended, or was stopped by :meth:`_stop_now`, and the wrist is
        being read afresh."""
        assert self._run is not None
        outcome = self._run.step()
        if outcome is None and not self._stop_now():
            return None
        self._run = None
        if outcome is None:
            self.services.robot.stop()  # stop here, then read the wrist still
            self._stops += 1
        elif not outcome.ok:
            self.finish("failed", reason=outcome.reason.value, detail=outcome.detail, **self._figures())
            return False
        self._read_again()
        return True

    def _read_again(self) -> None:
        self._window = WristWindow(self, self.p["side"], self.p["window_s"], self.p["settle_s"])

    def _figures(self, weight: float | None = None) -> dict[str, float | int]:
        raise NotImplementedError

    def on_pause(self) -> None:
        self.services.robot.stop()

    def on_resume(self) -> None:
        # the arm stopped part-way: read the wrist again where it stands, then go on
        self._run = None
        self._read_again()


@register_task("lower_until_rest")
class LowerUntilRest(LinesThenReads):
    """Lowers the closed ``side`` hand straight down to ``height_m`` over slot ``slot``'s shelf,
    then on by ``step_m`` at a time, no lower than ``floor_m``, until the wrist carries
    ``share`` less than it did with the bag hanging free (read, the arm still, before the first
    move); each step after the first stops where the wrist, read in the motion, says so. Ends ``done``
    with ``rests`` true, or false at ``floor_m`` (the release and the seated check after it
    judge such a bag); ``failed`` when a line cannot be planned or its motion
    is stopped (the executor's wrench watch, against ``force_max``)."""

    outcomes = ("done", "failed")
    params = (
        Param("slot", str, required=True, doc="a slot of the map: its shelf is what the bag lands on"),
        Param("side", str, "right", choices=SIDES),
        Param("holding", str, required=True, doc="the object in the hand (its template may be touched)"),
        Param("height_m", float, required=True, range=(0.0, 0.8), doc="the palm over the shelf for the first move"),
        Param("floor_m", float, required=True, range=(0.0, 0.8), doc="the palm never goes lower over the shelf"),
        Param("step_m", float, 0.02, (0.005, 0.1), doc="each further move down while the bag still hangs"),
        Param("share", float, 0.25, (0.05, 0.9), doc="the share of its hanging weight the shelf must take"),
    ) + MOVE_AND_READ

    def on_start(self, event: ElementEvent) -> str | None:
        self._shelf_z: float | None = None
        slot, why = slot_frame(self, self.p["slot"])
        if slot is None:
            self.finish("failed", reason="bad_params", detail=why)
            return None
        if self.p["floor_m"] > self.p["height_m"]:
            self.finish("failed", reason="bad_params", detail=f"floor_m {self.p['floor_m']:g} is above height_m "
                        f"{self.p['height_m']:g}")
            return None
        self._shelf_z = float(slot.position[2])
        self._hanging: float | None = None
        self._moves = 0
        self._begin(self.p["settle_s"])
        return None

    def _on_reading(self, force: np.ndarray) -> None:
        weight = weight_over_tare(self, force)
        if self._hanging is None:
            self._hanging = weight
        elif rests(self._hanging, weight, self.p["share"]):
            self.finish("done", rests=True, **self._figures(weight))
            return
        over = self._palm().position[2] - self._shelf_z
        target = self.p["height_m"] if self._moves == 0 else max(self.p["floor_m"], over - self.p["step_m"])
        if self._moves > 0 and over - target < 1e-3:
            self.finish("done", rests=False, **self._figures(weight))
            return
        self._move_to(target)

    def _stop_now(self) -> bool:
        """Whether the wrist, read now in the motion, carries the share less that says the bag
        rests (a bag whose corner meets the shelf during a step is not pressed on further; the
        first move presses a single CTB onto its corner, so it goes on)."""
        if self._hanging is None or self._moves == 1:
            return False
        force = np.asarray(self.services.robot.wrist_wrench(self.p["side"]).force, dtype=float)
        return rests(self._hanging, weight_over_tare(self, force), self.p["share"])

    def _move_to(self, over_shelf: float) -> None:
        self._moves += 1
        palm = self._palm().position
        self._run = hand_line(self, np.array([palm[0], palm[1], self._shelf_z + over_shelf]))

    def _palm(self) -> Pose:
        return palm_pose(self)

    def _figures(self, weight: float | None = None) -> dict[str, float | int]:
        out: dict[str, float | int] = {"moves": self._moves, "stopped": self._stops,
                                       "over_shelf_m": round(float(self._palm().position[2] - self._shelf_z), 3)}
        if self._hanging is not None:
            out["hanging_n"] = round(self._hanging, 1)
        if weight is not None:
            out["weight_n"] = round(weight, 1)
        return out


@register_task("let_go_onto_shelf")
class LetGoOntoShelf(LinesThenReads):
    """Opens the hand and follows a bag left on its fingers until the hand is free.

    Opened where it is, the bag tipped onto its back corner falls onto its bottom and the hand
    is free: the wrist, read still, carries less than ``max_weight_n`` over its tare either way
    and no hooking finger strains ``max_strain_nm`` (``verify_released``'s test). Else, when the
    wrist carries the bag (fallen forward onto the open fingers, half turned), the open hand
    goes on down by ``step_m`` (at most ``max_drop_m`` in all) for it to lie on its bottom;
    when the fingers are caught (they reach down through the gap between the handle's bar and
    the bag's face, and the bag leans on them, pushing the wrist up), the open hand rises by
    ``step_m`` (at most ``max_lift_m``), the fingers leaving the gap. Each move stops where the
    hand, read in the motion, is free. Ends ``done`` with ``free`` true or false
    (``verify_released`` then judges the hand); ``failed`` when a line cannot be planned or its
    motion is stopped."""

    outcomes = ("done", "failed")
    params = (
        Param("side", str, "right", choices=SIDES),
        Param("holding", str, required=True, doc="the object let go (its template may be touched)"),
        Param("fingers", list, ["index", "middle", "ring", "little"]),
        Param("max_strain_nm", float, 0.1, (0.01, 10.0), doc="a finger straining this much is caught"),
        Param("max_weight_n", float, 8.0, (0.5, 500.0), doc="a wrist this light carries no bag (verify_released's)"),
        Param("step_m", float, 0.02, (0.005, 0.1), doc="each move down, or up, while the bag is on the fingers"),
        Param("max_drop_m", float, 0.08, (0.0, 0.3), doc="the most the open hand goes down in all"),
        Param("max_lift_m", float, 0.08, (0.0, 0.3), doc="the most the open hand rises in all"),
        Param("open_s", float, 1.5, (0.1, 10.0), doc="for the fingers to open and the bag to fall"),
    ) + MOVE_AND_READ

    def on_start(self, event: ElementEvent) -> str | None:
        fingers = hooking_fingers(self)
        if fingers is None:
            return None
        self._fingers = fingers
        self.services.robot.set_hand(self.p["side"], HandPreset.OPEN)
        self._z0 = float(palm_pose(self).position[2])
        self._moves = {"down": 0, "up": 0}
        self._begin(self.p["open_s"])
        return None

    def _on_reading(self, force: np.ndarray) -> None:
        weight = weight_over_tare(self, force)
        way = None if self._free(force) else "down" if weight >= self.p["max_weight_n"] else "up"
        moved = self._z0 - float(palm_pose(self).position[2])
        left = {"down": self.p["max_drop_m"] - moved, "up": self.p["max_lift_m"] + moved}
        if way is None or left[way] < 1e-3:
            self.finish("done", free=way is None, **self._figures(weight))
            return
        self._moves[way] += 1
        step = min(left[way], self.p["step_m"])
        here = np.asarray(palm_pose(self).position, dtype=float)
        self._run = hand_line(self, here + [0.0, 0.0, -step if way == "down" else step], HandPreset.OPEN)

    def _stop_now(self) -> bool:
        return self._free(self.services.robot.wrist_wrench(self.p["side"]).force)

    def _free(self, force: np.ndarray) -> bool:
        """Nothing rests on or leans on the hand: the wrist light either way, no finger caught."""
        strain = finger_strain(self.services.robot.joint_state(), self._fingers)
        return (abs(weight_over_tare(self, np.asarray(force, dtype=float))) < self.p["max_weight_n"]
                and not fingers_on(strain, self.p["max_strain_nm"]))

    def _figures(self, weight: float | None = None) -> dict[str, float | int]:
        out: dict[str, float | int] = {"moves_down": self._moves["down"], "moves_up": self._moves["up"],
                                       "dropped_m": round(self._z0 - float(palm_pose(self).position[2]), 3)}
        if weight is not None:
            out["weight_n"] = round(weight, 1)
        return out
