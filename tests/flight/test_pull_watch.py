"""The pull is watched on the wrist force: a bag that is caught (a snag, a second strap the
robot did not see) cannot come out, and the pull stops with ``unexpected_force`` at the
template's expected wrench instead of dragging the rack. The steps run one at a time in one
process (the teleoperation baseline's ``step`` command), judged by the world oracle. The snag
holds the bag as a latched strap would: a stiff spring (position and attitude) to where the bag
sat, up to :data:`SNAG_HOLD_N`. (With the strap itself left latched the grasp already refuses:
the squeeze of a held bag loads the wrist past the grip's limit.)"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from flight.app import FlightApp
from flight.autonomy import Autonomy
from flight.simhost import SimHost
from flight.taskforce import ElementEvent
from scenarios.offline_link import offline_endpoint
from shared.clock import ManualClock
from shared.protocol import Command

MAX_STEP_S = 120.0
SNAG_HOLD_N = 300.0  # what the snag holds at most


class Snag:
    """A physics hook: a spring-damper holding the bag's pose, its force capped."""

    def __init__(self, sim, k: float = 20000.0, k_rot: float = 2000.0) -> None:
        self.body = sim.world.body("ctb")
        self.p0 = sim.data.xpos[self.body].copy()
        self.q0 = sim.data.xquat[self.body].copy()
        self.k, self.k_rot = k, k_rot

    def on_tick(self, sim, mission_time: float) -> None:
        d, b = sim.data, self.body
        vel = np.empty(6)
        mujoco.mj_objectVelocity(sim.model, d, mujoco.mjtObj.mjOBJ_BODY, b, vel, 0)  # (rot, lin), world
        force = -self.k * (d.xpos[b] - self.p0) - 2 * np.sqrt(self.k * 5.0) * vel[3:]
        dq = np.empty(4)
        mujoco.mju_negQuat(dq, self.q0)
        mujoco.mju_mulQuat(dq, d.xquat[b], dq)
        rot = np.empty(3)
        mujoco.mju_quat2Vel(rot, dq, 1.0)
        torque = -self.k_rot * rot - 2 * np.sqrt(self.k_rot * 0.5) * vel[:3]
        norm = float(np.linalg.norm(force))
        d.xfrc_applied[b, :3] = force * min(1.0, SNAG_HOLD_N / norm) if norm > 0 else force
        d.xfrc_applied[b, 3:] = np.clip(torque, -SNAG_HOLD_N * 0.2, SNAG_HOLD_N * 0.2)


def _step(auto: Autonomy, host: SimHost, clock: ManualClock, name: str) -> tuple[str | None, list[ElementEvent]]:
    """Run one named step to its end: (the engine's outcome, its events)."""
    command = Command("step", {"name": name})
    auto.app.dispatcher.resolve(command)(command, auto.app)
    assert auto.engine is not None
    events: list[ElementEvent] = []
    auto.engine.on_event(events.append)
    t0 = clock.now()
    while not auto.engine.finished and clock.now() - t0 < MAX_STEP_S:
        if not auto.tick():
            break
        host.tick()
    return auto.engine.outcome, events


@pytest.mark.slow
def test_a_pull_against_a_latched_strap_stops_on_the_wrist_force(tmp_path: Path) -> None:
    clock = ManualClock()
    app = FlightApp(offline_endpoint(tmp_path, clock), clock, {})
    host = SimHost(tmp_path, clock, seed=3, faults=[])
    auto = Autonomy(app, host.robot, clock, tmp_path, "test", planner_wrapper=host.planner,
                    on_mission_start=host.on_mission_start)
    try:
        for name in ("move_to_rack", "look", "approach", "press_buckle", "grasp_handle"):
            outcome, _ = _step(auto, host, clock, name)
            assert outcome == "succeeded", name
        assert host.oracle.strap_released()
        host.sim.world.hooks.append(Snag(host.sim))
        outcome, events = _step(auto, host, clock, "pull_bag")
        failed = [e for e in events if e.source.endswith(".step") and e.name == "failed"]
        assert outcome == "failed" and failed, [(e.source, e.name) for e in events]
        assert failed[0].payload["reason"] == "unexpected_force", failed[0].payload
        assert failed[0].payload["force_n"] > 80.0  # the ctb template's pull wrench
        assert host.oracle.bag_displacement() < 0.1  # not dragged out of the snag
    finally:
        auto.close()
        host.close()
