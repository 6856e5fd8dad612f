"""The teleoperation baseline's steps: the mission's pieces, commanded one at a time from the
ground (``step NAME``), each one library element with its params ("$slot": the bay the step
command names, as the mission's command does). Each runs as a Block of its own."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from flight.taskforce import BlockSpec
from shared.params import Param

__all__ = ["DEFAULT_SLOT", "TELEOP_STEPS", "TeleopStep"]

DEFAULT_SLOT = "lower-middle"  # a step without a slot: the paper's bag, as remove-ctb's


@dataclass(frozen=True)
class TeleopStep:
    """One step: the library element it runs and that element's params."""

    element: str
    params: Mapping[str, Any]

    def spec(self, name: str) -> BlockSpec:
        """Step ``name`` as a Block: it starts the element, and ends as the element does."""
        spec = BlockSpec(f"teleop_{name}", params=(Param("slot", str, DEFAULT_SLOT),)).add(
            "step", self.element, **self.params)
        ok = "succeeded" if self.element.endswith("_step") else "done"
        return (spec.connect("self.start", "step.start").connect(f"step.{ok}", "self.succeeded")
                .connect("step.failed", "self.failed"))


def _supervised(plan: dict[str, Any], step: str) -> TeleopStep:
    """An Affordance Task step, planned then executed (no check: the operator looks)."""
    return TeleopStep("supervised_step", {"plan_type": "plan_step", "plan_params": plan,
                                          "execute_type": "execute_step", "execute_params": {"step": step}})


TELEOP_STEPS: dict[str, TeleopStep] = {
    "move_to_rack": TeleopStep("move_near_object", {"station": "rack_front", "slot": "$slot",
                                                    "stand_off": [0.5, -0.25, 180.0]}),
    "look": TeleopStep("wait_for_templates", {"objects": ["restraint", "ctb"], "timeout_s": 20.0}),
    "approach": TeleopStep("move_near_object", {"station": "rack_front", "object": "ctb",
                                                "stand_off": [0.825, -0.25, 180.0], "max_move_m": 0.5}),
    "press_buckle": _supervised({"step": "press", "object": "restraint", "waypoint_set": "press_button"}, "press"),
    "verify_release": TeleopStep("verify_moved", {"object": "restraint", "step": "press", "min_move_m": 0.05,
                                                  "vanish_ok": True}),
    "grasp_handle": _supervised({"step": "grasp", "object": "ctb", "waypoint_set": "front_handle_right", "last": 1},
                                "grasp"),
    "verify_grasp": TeleopStep("verify_touch", {"side": "right", "pads": ["index", "middle", "ring", "little", "palm"],
                                                "min_n": 1.0, "min_pads": 2}),
    "pull_bag": TeleopStep("pull_near_object", {"station": "pull_out", "object": "ctb", "reference_step": "grasp",
                                                "stand_off": [1.275, -0.25, 180.0], "template": "ctb",
                                                "waypoint_set": "front_handle_right"}),
    "verify_bag_moved": TeleopStep("verify_moved", {"object": "ctb", "step": "grasp", "min_move_m": 0.3,
                                                    "axis": [1.0, 0.0, 0.0], "axis_frame": "object"}),
    "carry_clear": TeleopStep("move_near_object", {"station": "carry_clear", "object": "ctb", "reference_step": "grasp",
                                                   "stand_off": [1.625, -0.25, 180.0], "speed": 0.4,
                                                   "square_to": "$slot", "turn_about": [0.17, 0.0]}),
}
