"""Hand presets: joint targets per preset; grip effort scales the finger servos' torque limits.

POWER closes the fingers past any object they meet, so the servos squeeze it with a force set by
the effort; POINT keeps the index straight (for pressing buttons) and curls the rest away; HOOK
keeps the index and middle straight and folds the rest: two hands on one short bar, each hooking
with two fingers, their ring and little fingers clear of the bar's end posts and the thumbs
folded under the palms, clear of each other (POWER then closes the two straight fingers);
UNHOOK straightens the hooking fingers' outer links and keeps their knuckles bent, the fingers
pointing straight out of the palm's face: a hook that drew its bar up to the palm, the face
behind its fingers, cannot open (the opening fingers sweep into the face) but so slides out.
"""

from __future__ import annotations

from flight.robot.interface import HandPreset

__all__ = ["PRESETS", "MIN_EFFORT", "preset_targets"]

MIN_EFFORT = 0.05  # a servo with no torque at all would let the fingers flop

# joint suffix -> target (rad); missing suffixes are 0
PRESETS: dict[HandPreset, dict[str, float]] = {
    HandPreset.OPEN: {"thumb_0": 0.2},
    HandPreset.POWER: {
        "thumb_0": 1.2, "thumb_1": 0.2, "thumb_2": 0.9, "thumb_3": 0.9,
        "index_0": 1.55, "index_1": 1.55, "index_2": 1.2,
        "middle_0": 1.55, "middle_1": 1.55, "middle_2": 1.2,
        "ring_0": 1.55, "little_0": 1.55,
    },
    HandPreset.PINCH: {
        "thumb_0": 1.1, "thumb_1": 0.35, "thumb_2": 0.45, "thumb_3": 0.4,
        "index_0": 0.7, "index_1": 0.6, "index_2": 0.4,
        "middle_0": 0.7, "middle_1": 0.6, "middle_2": 0.4,
        "ring_0": 1.2, "little_0": 1.2,
    },
    HandPreset.HOOK: {
        "thumb_0": 1.2, "thumb_1": 0.2, "thumb_2": 0.9, "thumb_3": 0.9,
        "ring_0": 1.55, "little_0": 1.55,
    },
    HandPreset.UNHOOK: {
        "thumb_0": 0.2,
        "index_0": 1.55, "middle_0": 1.55, "ring_0": 0.9, "little_0": 0.9,
    },
    HandPreset.POINT: {
        "thumb_0": 1.3, "thumb_1": 0.5, "thumb_2": 0.9, "thumb_3": 0.8,
        "middle_0": 1.55, "middle_1": 1.55, "middle_2": 1.2,
        "ring_0": 1.55, "little_0": 1.55,
    },
}


def preset_targets(preset: HandPreset, hand_joints: tuple[str, ...]) -> dict[str, float]:
    """Targets for one hand's joints (names carry the ``r_``/``l_`` prefix)."""
    table = PRESETS[HandPreset(preset)]
    return {name: table.get(name[2:], 0.0) for name in hand_joints}
