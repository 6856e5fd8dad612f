"""The AT Supervisor (paper, section III.B): filtered object poses in, scene templates out.

On ``object_pose/<object>`` for an object of the dictionary it publishes ``scene/upsert``
with that object's Affordance Template at the pose (again whenever the pose moved by more
than ``min_move_m`` / ``min_turn_rad``, so the scene is not flooded with identical updates).
:meth:`poll`, called by the flight loop, publishes ``scene/remove`` for every placed object
whose newest pose is older than ``stale_after`` seconds of mission time.
"""

from __future__ import annotations

from flight.perception.dictionary import ObjectDictionary
from flight.geometry import angle_error, position_error
from flight.perception.messages import SCENE_REMOVE, SCENE_UPSERT, ObjectPose, TemplatePlacement
from flight.topics import TopicBus
from shared.clock import Clock

__all__ = ["ATSupervisor"]


class ATSupervisor:
    def __init__(
        self,
        bus: TopicBus,
        dictionary: ObjectDictionary,
        clock: Clock,
        *,
        stale_after: float = 2.0,
        min_move_m: float = 0.0005,
        min_turn_rad: float = 0.002,
    ) -> None:
        if stale_after <= 0:
            raise ValueError(f"stale_after must be > 0 s, got {stale_after}")
        self.bus = bus
        self.dictionary = dictionary
        self.clock = clock
        self.stale_after = stale_after
        self.min_move_m = min_move_m
        self.min_turn_rad = min_turn_rad
        self._placed: dict[str, TemplatePlacement] = {}
        self._last_seen: dict[str, float] = {}
        bus.subscribe("object_pose/*", self._on_pose)

    @property
    def placed(self) -> dict[str, TemplatePlacement]:
        """The templates this supervisor has put in the scene, by object."""
        return dict(self._placed)

    def _on_pose(self, msg: ObjectPose) -> None:
        spec = self.dictionary.objects.get(msg.object)
        if spec is None:
            return
        self._last_seen[msg.object] = max(msg.stamp, self._last_seen.get(msg.object, msg.stamp))
        old = self._placed.get(msg.object)
        if old is not None and (
            position_error(old.pose, msg.pose) <= self.min_move_m and angle_error(old.pose, msg.pose) <= self.min_turn_rad
        ):
            return
        placement = TemplatePlacement(msg.object, spec.template, msg.pose, msg.stamp)
        self._placed[msg.object] = placement
        self.bus.publish(SCENE_UPSERT, placement)

    def poll(self) -> list[str]:
        """Remove templates whose pose went stale; returns the objects removed."""
        now = self.clock.now()
        gone = [name for name in self._placed if now - self._last_seen[name] > self.stale_after]
        for name in gone:
            del self._placed[name]
            del self._last_seen[name]
            self.bus.publish(SCENE_REMOVE, name)
        return gone
