"""The remove-ctb mission Block on the simulated robot in the test rig, for a bag of a given mass,
size and friction (or a trial folder's world): what the grip holds, without perception's cost.
The oracle stands in for perception and the AT supervisor (each tick the templates go where the
objects are), so this measures the hands and the physics, not the seeing.

usage: python -m tests.flight.rig_mission MASS_KG single|half FRICTION [max_s]
       python -m tests.flight.rig_mission TRIAL_DIR [max_s]
Prints each step's end and, last, the outcome and where the bag is (held, on the floor)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from flight.robot.sim.world_spec import BAG_SIZES, BagSpec, WorldSpec, world_from_dict
from flight.slots import load_slots
from flight.stations import load_stations
from flight.taskforce import ElementEvent
from scenarios import replay
from tests.flight.task_rig import TaskRig
from tests.planning.flight_world import PlanningWorldFixture

ENDS = ("succeeded", "failed", "done", "light", "heavy", "tall", "short", "within", "over")


def main(argv: list[str]) -> None:
    slot = "lower-middle"
    if Path(argv[0]).is_dir():
        _, params, _, _, world_data, _ = replay.trial_inputs(Path(argv[0]))
        spec, slot, rest = world_from_dict(world_data), params.get("slot", slot), argv[1:]
    else:
        if argv[1:2] and argv[1] not in BAG_SIZES:
            raise ValueError(f"the size must be one of {sorted(BAG_SIZES)}, got {argv[1]!r}")
        spec = WorldSpec(bag=BagSpec(mass_kg=float(argv[0]), size=argv[1], friction=float(argv[2])))
        rest = argv[3:]
    max_s = float(rest[0]) if rest else 400.0
    world = PlanningWorldFixture(spec=spec)
    world.place_from_truth("ctb", "restraint")
    rig = TaskRig(world)
    rig.services.slots.update(load_slots())
    rig.services.stations.update(load_stations())
    printed: set[int] = set()

    def tick(events: list[ElementEvent]) -> None:
        world.place_from_truth("ctb", "restraint")
        for e in events:
            if e.seq in printed or e.name not in ENDS or e.source.count(".") > 3:
                continue
            printed.add(e.seq)
            z = world.oracle.object_pose("ctb").position[2]
            print(f"{world.clock.now():7.1f} {e.source} {e.name} {str(dict(e.payload))[:160]} | bag z {z:.3f}",
                  flush=True)

    t0 = time.monotonic()
    outcome, _ = rig.run(("mission", "remove_ctb", {"slot": slot}), max_s=max_s, on_tick=tick)
    print(f"outcome {outcome} (None: asked for help or out of time) held {world.oracle.bag_held()} "
          f"on the floor {world.oracle.bag_on_floor()}; {time.monotonic() - t0:.0f} s of wall time")


if __name__ == "__main__":
    try:
        main(sys.argv[1:])
    except (IndexError, ValueError) as exc:
        sys.exit(f"rig_mission: {exc}\n{__doc__.split('usage:')[1].split('Prints')[0].rstrip()}")
