"""Opening and closing hands where they are, the arms still: letting go of what a hand holds, or
closing two hands together on one handle (each hook drags what it closes on towards its palm:
closed one after the other, the first would pull the bag from under the second)."""

from __future__ import annotations

from flight.robot.interface import HandPreset
from flight.task_library.holding import SIDES
from flight.taskforce import ElementEvent, Param, Task, register_task

__all__ = ["CloseHands", "OpenHand"]


@register_task("open_hand")
class OpenHand(Task):
    """Opens a hand where it is (letting go of what it holds, the arm still) and waits
    ``settle_s`` for the fingers to open and what it held to come to rest; ``point`` opens only
    the index (a hook of the index let go where the other fingers, opened, would push on what
    it held). ``unhook`` straightens the fingers' outer links only, the knuckles
    bent: a hook that drew its bar up to the palm, the face just behind its fingers, cannot open
    (the opening fingers meet the face), but so slides up off the bar."""

    outcomes = ("done", "failed")
    params = (
        Param("side", str, "right", choices=SIDES),
        Param("settle_s", float, 1.5, (0.1, 10.0)),
        Param("preset", str, "open", choices=(HandPreset.OPEN.value, HandPreset.POINT.value, HandPreset.UNHOOK.value)),
    )
    repeat_safe = True  # an open hand opened again does nothing

    def on_start(self, event: ElementEvent) -> str | None:
        self.services.robot.set_hand(self.p["side"], HandPreset(self.p["preset"]))
        self._since = self.now
        return None

    def update(self) -> str | None:
        return "done" if self.now - self._since >= self.p["settle_s"] else None


@register_task("close_hands")
class CloseHands(Task):
    """Closes the hands ``sides`` together (POWER at grip ``effort``) and waits ``settle_s`` for
    the fingers to close and what they hold to settle; ``verify_held`` then checks each hand."""

    outcomes = ("done", "failed")
    params = (
        Param("sides", list, list(SIDES), doc="the hands to close, each once"),
        Param("effort", float, 1.0, (0.05, 1.0), doc="grip effort: two hooks on one bar close at half"),
        Param("settle_s", float, 1.5, (0.5, 10.0), doc="the fingers take 0.5 s or more to close"),
    )
    repeat_safe = True  # a closed hand closed again does nothing

    def on_start(self, event: ElementEvent) -> str | None:
        sides = self.p["sides"]
        wrong = [s for s in sides if s not in SIDES]
        if not sides or wrong or len(set(sides)) != len(sides):
            self.finish("failed", reason="bad_params", detail=f"sides must name each of {list(SIDES)} at most once, "
                        f"got {sides!r}")
            return None
        for side in sides:
            self.services.robot.set_hand(side, HandPreset.POWER, self.p["effort"])
        self._since = self.now
        return None

    def update(self) -> str | None:
        return "done" if self.now - self._since >= self.p["settle_s"] else None
