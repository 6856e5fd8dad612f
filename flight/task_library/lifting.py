"""Finishing a lift the loaded arm fell short of, with the carriage's vertical slide.

The arm's controller compensates its own weight, not the bag's: under a heavy bag it sags, and
a hand line planned to lift the bag's front until the bag hangs in the hook may end centimetres
short, with the bag's back still on the ledge. Carried off the ledge then, the bag swings down
to its hanging pitch as its back leaves the edge and can prise the hook open. The slide lifts
the whole robot, arm posture and all, so the hand rises by what the slide does; more of the
bag's weight comes onto the hand as it rises and the arm sags further, so the shortfall is read
again from the encoders after each rise until it is made up. Reaching the line's end is not
proof that the bag hangs (a bag turned in its bay, or heavier, still rests on the ledge): the
slide then rises on by small steps for as long as each puts more of the bag's weight on the
wrist; once a step adds nothing, the bag's back has left the ledge. A bag heavier than one arm
is rated to carry shows it on the wrist before it hangs (its back still on the ledge): the rise
stops, the slide goes back down until the bag rests, and the Task fails ``over_payload`` (never
hung on one hook; ``heft_bag`` weighs a bag before its pull, so one this heavy is rare here).
Two hands on one handle rise the same way, each wrist within one arm's payload; their height
to reach is then the rise asked for (no arm line was planned). The hand's height is the robot's
own forward kinematics, the load its wrist sensors; the bag's mass is never known."""

from __future__ import annotations

from typing import Any

import numpy as np

from flight.robot.description import ARM_PAYLOAD_N, CARRIAGE_Z_RANGE
from flight.task_library.holding import SIDES, WristWindow, weight_over_tare
from flight.task_library.memory import memory_of
from flight.task_library.slide import move_slide, slide_z, stopped_by_fault
from flight.taskforce import ElementEvent, Param, Task, register_task
from shared.operator_vocabulary import OVER_PAYLOAD

__all__ = ["MakeUpLift"]

TOGETHER = "both"  # a refusal for what the hands carry together, not one wrist
LOST_SHARE = 0.5  # a rise never takes weight off the hand: a load fallen below this share of its peak is a bag let go


@register_task("make_up_lift")
class MakeUpLift(Task):
    """Raises the carriage by the height the first of the hands ``sides`` fell short of the end
    of step ``step``'s plan (a ``plan_hand_line`` lift), read from the encoders, in up to
    ``max_rounds`` rises (without a step: of ``rise_m`` over where it was at the start); then on
    in steps of ``probe_m`` while each step puts more than ``gain_n`` more weight on the wrists
    (the bag's back still rests on the ledge: rising takes more of its weight; once it hangs,
    rising lifts no more), all within ``max_rise_m``. Watched on each wrist: a load above
    ``payload_n`` over its tare is more than one arm may carry, and the hands' load over
    ``total_n`` more than their hooks may hold (the slide goes back down until the hands bear
    under ``rest_share`` of it, and the Task fails ``over_payload``); one above
    ``max_weight_n`` is the bag caught on the rack above, not its weight, and stops the rise; a load (summed over the
    hands) of ``min_load_n`` or more fallen under half its peak (read still) is the bag come out
    of the hooks: ``failed`` ``not_held``, never ``done``."""

    outcomes = ("done", "failed")
    params = (
        Param("step", str, "", doc="the step whose plan's end the hand should have reached ('': rise_m)"),
        Param("rise_m", float, 0.0, (0.0, 0.5), doc="without a step: the height to rise by at least"),
        Param("sides", list, ["right"], doc="the hands that hold the load (the first one's height is read)"),
        Param("tolerance_m", float, 0.01, (0.001, 0.1), doc="a shortfall this small is left alone"),
        Param("max_rise_m", float, 0.12, (0.0, 0.5), doc="the most the carriage rises in all"),
        Param("max_rounds", int, 3, (1, 10), doc="rises to make up the shortfall, each read again from the encoders"),
        Param("probe_m", float, 0.01, (0.0, 0.1), doc="each further rise while the load grows (0: none)"),
        Param("gain_n", float, 2.0, (0.1, 50.0), doc="a further rise that adds less weight than this: the bag hangs"),
        Param("speed", float, 0.5, (0.05, 1.0), doc="share of the slide's command speed"),
        Param("payload_n", float, ARM_PAYLOAD_N, (1.0, 1000.0), doc="N over a wrist's tare its arm may carry: "
              "more stops the rise and lets the slide back down"),
        Param("max_weight_n", float, 200.0, (10.0, 1000.0), doc="N over a wrist's tare: more stops the rise"),
        Param("total_n", float, 1000.0, (1.0, 1000.0), doc="N over the tares the hands may carry together (what "
              "their hooks hold): more stops the rise and lets the slide back down, as the payload does"),
        Param("min_load_n", float, 8.0, (0.0, 100.0), doc="a load that never reached this is no bag (an empty hand): "
              "its fall is not watched"),
        Param("rest_share", float, 0.25, (0.0, 1.0), doc="going back down over the payload, the slide stops where "
              "the hands carry less than this share of the load they refused (the bag rests)"),
        Param("settle_s", float, 0.5, (0.0, 5.0), doc="after each rise, for the arm to settle under the load"),
        Param("window_s", float, 0.3, (0.05, 5.0), doc="the wrist's load is read over this window, the arm still"),
    )
    repeat_safe = True  # it reads the shortfall afresh: run again, it rises only by what is missing

    def on_start(self, event: ElementEvent) -> str | None:
        sides = self.p["sides"]
        if not sides or any(s not in SIDES for s in sides) or len(set(sides)) != len(sides):
            self.finish("failed", reason="bad_params", detail=f"sides must name each of {list(SIDES)} at most once, "
                        f"got {sides!r}")
            return None
        self._sides: list[str] = list(sides)
        self._z0 = self._slide_z()
        if self.p["step"]:
            plan = memory_of(self).plan(self.p["step"])
            if plan is None or not plan.segments:
                self.finish("failed", reason="no_plan", detail=f"no plan of step {self.p['step']!r} to finish")
                return None
            self._target_z = float(plan.segments[-1].target.position[2])
        elif self.p["rise_m"] > 0:
            self._target_z = self._palm_z() + self.p["rise_m"]
        else:
            self.finish("failed", reason="bad_params", detail="make_up_lift needs a step to finish or a rise_m > 0")
            return None
        self._rounds, self._probes, self._moving = 0, 0, False
        self._windows = self._settled_windows()
        self._loads: list[float] = []  # the wrists' summed load after each settle (N over the tares)
        self._refused: dict[str, Any] | None = None  # over the payload: going back down, then failing
        return None

    def update(self) -> str | None:
        robot = self.services.robot
        if stopped_by_fault(self, self._moving):
            return None
        if self._moving:
            status = robot.trajectory_status()
            weights = {side: self._weight(side, np.asarray(robot.wrist_wrench(side).force, dtype=float))
                       for side in self._sides}
            if self._refused is not None:
                rests = sum(weights.values()) < self.p["rest_share"] * self._refused["weight_n"]
                if rests:
                    robot.stop()
                if rests or not status.active:
                    self._refuse_done()
                return None
            side, weight = max(weights.items(), key=lambda kv: kv[1])
            if weight > self.p["max_weight_n"]:
                robot.stop()
                self.finish("failed", reason="unexpected_force", detail=f"the {side} wrist carries {weight:.0f} N over "
                            f"its tare while the carriage rises (> {self.p['max_weight_n']:g} N): caught on something",
                            weight_n=round(weight, 1))
                return None
            if weight > self.p["payload_n"]:
                self._refuse(side, weight)
                return None
            if sum(weights.values()) > self.p["total_n"]:
                self._refuse(TOGETHER, sum(weights.values()))
                return None
            if status.active:
                return None
            self._moving, self._windows = False, self._settled_windows()
        if not all([w.sample() for w in self._windows.values()]):
            return None
        weights = {side: self._weight(side, w.mean()) for side, w in self._windows.items()}
        self._loads.append(sum(weights.values()))
        side, weight = max(weights.items(), key=lambda kv: kv[1])
        if weight > self.p["payload_n"]:
            self._refuse(side, weight)
            return None
        if self._loads[-1] > self.p["total_n"]:
            self._refuse(TOGETHER, self._loads[-1])
            return None
        if max(self._loads) >= self.p["min_load_n"] and self._loads[-1] < LOST_SHARE * max(self._loads):
            self.finish("failed", reason="not_held", detail=f"the wrists' load fell from {max(self._loads):.0f} to "
                        f"{self._loads[-1]:.0f} N as the slide rose: the bag came out of the hook",
                        weight_n=round(self._loads[-1], 1), peak_n=round(max(self._loads), 1))
            return None
        short = self._target_z - self._palm_z()
        risen = self._slide_z() - self._z0
        room = min(self.p["max_rise_m"] - risen, CARRIAGE_Z_RANGE[1] - self._slide_z())
        figures = {"short_mm": round(short * 1e3, 1), "risen_mm": round(risen * 1e3, 1), "rounds": self._rounds,
                   "probes": self._probes, "weight_n": round(self._loads[-1], 1)}
        if len(self._sides) > 1:
            figures["weights_n"] = {s: round(w, 1) for s, w in weights.items()}
        if short > self.p["tolerance_m"] and self._rounds < self.p["max_rounds"] and room > 1e-3:
            self._rise(min(short, room))
            self._rounds += 1
            return None
        growing = self._probes == 0 or self._loads[-1] - self._loads[-2] > self.p["gain_n"]
        if growing and self.p["probe_m"] > 0 and room > 1e-3:
            self._rise(min(self.p["probe_m"], room))
            self._probes += 1
            return None
        # hanging (the last rise lifted no more), or out of room: the carry's own check looks
        # that it is held
        self.finish("done", limited=bool(growing and self.p["probe_m"] > 0), **figures)
        return None

    def on_pause(self) -> None:
        self.services.robot.stop()

    def on_resume(self) -> None:
        self._moving, self._windows = False, self._settled_windows()  # read again, then rise by what is missing
        if self._refused is not None:
            self._refuse(self._refused["side"], self._refused["weight_n"])  # on back down

    def _refuse(self, side: str, weight: float) -> None:
        """Over the payload: stop, and take the slide back down towards where the Task began,
        until the bag rests again (lowered further, the hand would press it onto what it rests
        on: a bag that slid out as its front rose rests on its back edge and the platform)."""
        robot = self.services.robot
        robot.stop()
        z = self._slide_z()
        self._refused = {"side": side, "weight_n": round(weight, 1), "risen_mm": round((z - self._z0) * 1e3, 1)}
        if z - self._z0 <= 1e-3:
            self._refuse_done()
            return
        move_slide(self, self._z0, self.p["speed"])
        self._moving = True

    def _refuse_done(self) -> None:
        assert self._refused is not None
        r = self._refused
        if r["side"] == TOGETHER:
            told = (f"the hands carry {r['weight_n']:.1f} N together over their tares, more than their hooks may "
                    f"({self.p['total_n']:.1f} N)")
        else:
            told = (f"the {r['side']} wrist carries {r['weight_n']:.1f} N over its tare, more than one arm may carry "
                    f"({self.p['payload_n']:.1f} N)")
        self.finish("failed", reason=OVER_PAYLOAD, detail=f"{told}: the bag is not hung on them; the slide went back "
                    f"down until the bag rested", **r)

    def _settled_windows(self) -> dict[str, WristWindow]:
        """Each wrist's load read once the arm has settled under it where it stands now."""
        return {side: WristWindow(self, side, self.p["window_s"], self.p["settle_s"]) for side in self._sides}

    def _weight(self, side: str, force: np.ndarray) -> float:
        return weight_over_tare(self, force, side)

    def _rise(self, dz: float) -> None:
        move_slide(self, self._slide_z() + dz, self.p["speed"])
        self._moving = True

    def _slide_z(self) -> float:
        return slide_z(self)

    def _palm_z(self) -> float:
        s = self.services
        return float(s.planner.site_pose(self._sides[0], s.robot.joint_state()).position[2])
