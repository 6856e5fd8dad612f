"""The harness's flight crash (fault ``flight_crash``): SIGKILL the flight process once a step of
the mission has begun to move the robot, and start it again a while later.

The trigger is the flight's own journal in the run folder (``taskforce.jsonl``, written the moment
a Task starts, at any link delay): the step's ``execute`` Task starting (its plan made, the robot
set moving), or the step itself for a step that is one Task; ``after_s`` mission seconds later the
flight is killed. While it is down nothing runs the mission clock (the flight, its master, froze
it for physics), so the harness runs it at the trial's rate: the downtime is mission time, as a
real crash's is (the ground and the link go on). ``restart_after_s`` mission seconds after the
kill the harness stops the clock again and starts the flight with the same arguments (the
process's start-up on this machine is not part of the modelled downtime; at x669 its few wall
seconds would be an hour). The restarted sim host lets the world go on for the time the flight
was down, the robot holding where it stopped; the autonomy finds only its journal and its store.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from shared.clock import SharedClock
from shared.states import ElementState

__all__ = ["FlightCrash", "refuse_in_teleop", "JOURNAL"]

JOURNAL = "taskforce.jsonl"  # the flight's TaskForce journal in the run folder (flight.runner)


def refuse_in_teleop(faults: list[tuple[str, dict[str, Any]]], mode: str) -> None:
    """A restarted flight resumes the mission Block from its journal; a teleoperated step is a
    Block of its own that it does not rebuild, so a crash has no meaning there."""
    from scenarios.scenario_file import ScenarioError

    if mode == "teleop" and any(name == "flight_crash" for name, _ in faults):
        raise ScenarioError("--fault flight_crash", "mode",
                            "flight_crash needs --mode supervisory (a restarted flight resumes the mission Block, "
                            "not a teleoperated step)")


class _JournalTail:
    """The records appended to a journal since the last look (a new journal starts it over)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._offset = 0
        self._inode: int | None = None
        self._partial = b""

    def new_records(self) -> list[dict[str, Any]]:
        try:
            st = os.stat(self.path)
        except OSError:
            return []
        if st.st_ino != self._inode or st.st_size < self._offset:
            self._inode, self._offset, self._partial = st.st_ino, 0, b""
        if st.st_size == self._offset:
            return []
        with open(self.path, "rb") as f:
            f.seek(self._offset)
            data = f.read()
        self._offset += len(data)
        *lines, self._partial = (self._partial + data).split(b"\n")
        out = []
        for line in lines:
            try:
                out.append(json.loads(line))
            except ValueError:
                continue
        return out


@dataclass
class FlightCrash:
    """One ``flight_crash`` of a trial; :meth:`poll` it from the runner's wait loop."""

    run_dir: Path
    step: str
    restart_after_s: float
    after_s: float = 0.0
    say: Callable[[str], None] = print
    state: str = "armed"  # armed -> triggered -> down -> restarted
    triggered_at: float | None = None  # mission time the step's motion began
    killed_at: float | None = None
    restarted_at: float | None = None
    _tail: _JournalTail = field(init=False)
    _watch: str | None = field(default=None, init=False)  # the element path whose start triggers

    def __post_init__(self) -> None:
        self._tail = _JournalTail(Path(self.run_dir) / JOURNAL)

    def poll(self, stack: Any) -> None:
        now = stack.clock.now()
        if self.state == "armed":
            for rec in self._tail.new_records():
                self._see(rec)
            return
        if self.state == "triggered" and now >= self.triggered_at + self.after_s:
            self._kill(stack)
        elif self.state == "down" and now >= self.killed_at + self.restart_after_s:
            SharedClock(stack.clock_path, master=True).set_rate(0.0)  # the restarted flight runs it
            stack.start("flight")
            self.restarted_at = stack.clock.now()
            self.state = "restarted"
            self.say(f"flight_crash: flight started again at t={self.restarted_at:.2f}")

    def _see(self, rec: dict[str, Any]) -> None:
        if rec.get("k") == "hdr":
            paths = rec.get("paths") or []
            root = rec.get("root", "")
            step = f"{root}.{self.step}"
            self._watch = f"{step}.execute" if f"{step}.execute" in paths else step if step in paths else None
        elif rec.get("k") == "st" and rec.get("p") == self._watch and rec.get("s") == int(ElementState.RUNNING):
            self.triggered_at = float(rec["t"])
            self.state = "triggered"

    def _kill(self, stack: Any) -> None:
        stack.kill("flight")
        # the dead master froze the clock mid-physics: the harness runs it until the restart
        SharedClock(stack.clock_path, master=True).set_rate(stack.rate)
        self.killed_at = stack.clock.now()
        self.state = "down"
        self.say(f"flight_crash: SIGKILL of the flight at t={self.killed_at:.2f}, {self._watch} began at "
                 f"t={self.triggered_at:.2f}; restart in {self.restart_after_s:g} s")

    def figures(self) -> dict[str, Any]:
        """For the summary: when the step's motion began, when the flight was killed and restarted."""
        return {"step": self.step, "after_s": self.after_s, "restart_after_s": self.restart_after_s,
                "motion_began_at": self.triggered_at, "killed_at": self.killed_at, "restarted_at": self.restarted_at}
