"""Outage or loss: when nothing at all comes back from the peer, the link is down, not lossy.

A lossy link still answers: some copies, some acks, some of the peer's own traffic get through.
When nothing at all is heard while an answer is due, the link is out, and retransmitting into
it wastes bytes (every round, copies of every pending bundle) while the estimator that sizes
redundancy would read the silence as loss. So an end in an outage sends only small probes,
and when anything is heard again (a contact begins) it sends one round of everything pending:
delivery resumes about a round trip after the link does. The ground leads the probing (and
keeps a quiet link alive); the flight's downlink, the scarce way, carries few probes.

* :class:`ContactPlan` -- the link profile's planned loss of signal, on the mission clock and
  known to both ends: nothing is sent inside a planned gap, ack timers do not run through one,
  and what is pending goes out when it ends.
* :class:`LinkWatch` -- one end's view of the link: when it last heard the peer, whether it
  is in an outage, when to probe, and whether the peer's lost rounds fell in a silence. The
  leading end keeps a quiet link alive with a probe now and then, so that it finds an outage
  with nothing to send and probes through it: the peer's data then follows the link's return
  within about a round trip and a half.

A probe is an ack bundle with no streams (every other ack names at least one stream); the peer
answers a probe with an ack. Nothing here touches the wire or a clock: the delivery endpoint
passes the times in.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

__all__ = [
    "PlannedGap",
    "ContactPlan",
    "LinkWatch",
    "LEADING_DIRECTION",
    "LEAD_PROBE_RTTS",
    "FOLLOW_PROBE_RTTS",
    "PROBE_OUTAGE_SHARE",
    "SILENCE_RTTS",
    "KEEPALIVE_RTTS",
]

# One end's probe tells the other that the link is back, and the other's answer tells it, so one
# prober serves both. The end that sends up (the ground) leads: it keeps a quiet link alive and
# probes an outage every half RTT, so the flight's data follows within ~1.5 RTT of the link's
# return. The flight's downlink is the scarce way: it probes every 4 RTTs, as the fallback for a
# ground that is not probing, and finds an outage only by what it sends itself.
LEADING_DIRECTION = "up"
LEAD_PROBE_RTTS = 0.45  # a little under half: the worst phase plus serialization stays under 1.5 RTT
FOLLOW_PROBE_RTTS = 4.0
PROBE_OUTAGE_SHARE = 1 / 256  # ...or every 1/256 of the outage so far: a long one costs log(length) probes
SILENCE_RTTS = 4.0  # nothing heard for this many RTTs: the peer's rounds lost in it are not loss
KEEPALIVE_RTTS = 4.0  # a quiet link is probed after this many RTTs of silence (at least
KEEPALIVE_MIN_S = 10.0  # this long: a heartbeat, not chatter on a near link)...
KEEPALIVE_IDLE_SHARE = 0.25  # ...or a quarter of the time since data last moved, if longer
RTT_FLOOR_S = 0.25  # the RTT these shares are taken of, at least (a local link's is ~0)
_KEPT_SILENCES = 16
_MAX_OCCURRENCES = 100_000  # of a periodic gap inside one interval (a plan is not a busy loop)


@dataclass(frozen=True)
class PlannedGap:
    """A planned loss of signal from ``start_s`` (mission clock) for ``duration_s``, repeated
    every ``every_s`` if given (an orbit's occultation)."""

    start_s: float
    duration_s: float
    every_s: float | None = None

    def occurrences(self, a: float, b: float) -> list[tuple[float, float]]:
        """The (start, end) of each occurrence that overlaps [a, b]."""
        if self.every_s is None:
            end = self.start_s + self.duration_s
            return [(self.start_s, end)] if self.start_s <= b and end > a else []
        first = max(0, math.floor((a - self.start_s - self.duration_s) / self.every_s) + 1)
        out = []
        k = first
        while len(out) < _MAX_OCCURRENCES:
            start = self.start_s + k * self.every_s
            if start > b:
                break
            if start + self.duration_s > a:
                out.append((start, start + self.duration_s))
            k += 1
        return out


@dataclass(frozen=True)
class ContactPlan:
    """When the link is planned to be down; empty (no plan) by default."""

    gaps: tuple[PlannedGap, ...] = ()

    def __bool__(self) -> bool:
        return bool(self.gaps)

    def gap_end(self, t: float) -> float | None:
        """When the planned gap ``t`` falls in ends (gaps that touch run on), or None: the
        plan has the link up at ``t``."""
        end = None
        while True:
            later = [e for g in self.gaps for s, e in g.occurrences(t, t) if s <= t < e]
            if not later:
                return end
            end = t = max(later)

    def stretch(self, start: float, due: float) -> float:
        """``due`` pushed later by the planned gap time after ``start``: an answer cannot come
        back while the link is planned down, so a timer does not run through a gap."""
        if not self.gaps:
            return due
        pushed = due
        while True:
            down = _merged_length([iv for g in self.gaps for iv in g.occurrences(start, pushed)], start, pushed)
            if pushed - down >= due - 1e-9:
                return pushed
            pushed = due + down


def _rtt(srtt: float) -> float:
    return max(srtt, RTT_FLOOR_S)


def _merged_length(intervals: list[tuple[float, float]], a: float, b: float) -> float:
    total, reach = 0.0, a
    for s, e in sorted(intervals):
        s, e = max(s, reach), min(e, b)
        if e > s:
            total += e - s
            reach = e
    return total


class LinkWatch:
    """One end's view of the link from what it hears (see the module docstring)."""

    def __init__(self, plan: ContactPlan | None = None, *, leads: bool = False) -> None:
        self.plan = plan or ContactPlan()
        self.leads = leads
        self.probe_rtts = LEAD_PROBE_RTTS if leads else FOLLOW_PROBE_RTTS
        self.last_heard: float | None = None
        self.last_data: float | None = None  # data sent or received: a quiet link's keepalive slows from it
        self.out_since: float | None = None
        self.outages = 0
        self._next_probe: float | None = None  # in an outage
        self._keepalive_sent: float | None = None  # a keepalive probe not answered yet
        self._silences: deque[tuple[float, float]] = deque(maxlen=_KEPT_SILENCES)

    @property
    def out(self) -> bool:
        """In an outage: nothing heard since a round's or a keepalive's answer was due."""
        return self.out_since is not None

    def heard(self, now: float, srtt: float, *, data: bool) -> bool:
        """A valid bundle came from the peer (``data``: a data bundle, not an ack or probe).
        True when it ends an outage: a contact begins, and what is pending goes out once, now."""
        if self.last_heard is not None and now - self.last_heard >= SILENCE_RTTS * _rtt(srtt):
            self._silences.append((self.last_heard, now))
        self.last_heard = now if self.last_heard is None else max(self.last_heard, now)
        if data:
            self.talked(now)
        ended = self.out_since is not None
        self.out_since = self._next_probe = self._keepalive_sent = None
        return ended

    def talked(self, now: float) -> None:
        """Data went out or came in."""
        self.last_data = now if self.last_data is None else max(self.last_data, now)

    def timed_out(self, round_start: float, now: float) -> bool:
        """A round sent at ``round_start`` has had no ack in its time. True when nothing at all
        has been heard since it left (the link is out: probe, do not retransmit); False when
        something was (the round was lost: retransmit)."""
        if self.out_since is not None:
            return True
        if self.last_heard is not None and self.last_heard >= round_start:
            return False
        self._go_out(now)
        return True

    def probe_due(self, now: float, srtt: float, rto: float) -> bool:
        """Whether to send a probe now. In an outage: every ``probe_rtts`` RTTs, or every 1/256
        of the outage so far once that is longer. On a quiet link, if this end leads: a keepalive
        once nothing has been heard for ``KEEPALIVE_RTTS`` RTTs (10 s at least) or a quarter of
        the time since data last moved, so that it finds an outage with nothing to send and
        probes through it for the peer's data; an unanswered keepalive starts an outage. None
        inside a planned gap."""
        if self.plan.gap_end(now) is not None:
            return False
        if self.out_since is None:
            if self._keepalive_sent is None:
                due = self._keepalive_due(srtt)
                if due is None or now < due:
                    return False
                self._keepalive_sent = now
                return True
            if now < self.plan.stretch(self._keepalive_sent, self._keepalive_sent + rto):
                return False
            self._go_out(now)
        if self._next_probe is None or now < self._next_probe:
            return False
        self._next_probe = now + max(self.probe_rtts * _rtt(srtt), (now - self.out_since) * PROBE_OUTAGE_SHARE)
        return True

    def next_event(self, now: float, srtt: float, rto: float) -> float | None:
        """When :meth:`probe_due` should next be asked (never inside a planned gap)."""
        if self.out_since is not None:
            t = self._next_probe
        elif self._keepalive_sent is not None:
            t = self.plan.stretch(self._keepalive_sent, self._keepalive_sent + rto)
        else:
            t = self._keepalive_due(srtt)
        if t is None:
            return None
        resume = self.plan.gap_end(max(t, now))
        return t if resume is None else resume

    def in_silence(self, since: float, srtt: float) -> bool:
        """Whether nothing was heard from the peer for an outage's length (``SILENCE_RTTS``
        RTTs) at some point after ``since``: rounds the peer sent since then that never came
        were lost to the outage, and the loss estimate must not learn from them."""
        threshold = SILENCE_RTTS * _rtt(srtt)
        return any(end - max(start, since) >= threshold for start, end in self._silences)

    def _keepalive_due(self, srtt: float) -> float | None:
        if not self.leads or self.last_heard is None:  # nobody heard yet: nobody to keep
            return None
        due = self.last_heard + max(KEEPALIVE_RTTS * srtt, KEEPALIVE_MIN_S)
        if self.last_data is not None:  # t - heard >= (t - data) * share
            due = max(due, (self.last_heard - KEEPALIVE_IDLE_SHARE * self.last_data) / (1 - KEEPALIVE_IDLE_SHARE))
        return due

    def _go_out(self, now: float) -> None:
        self.out_since = self._next_probe = now
        self._keepalive_sent = None
        self.outages += 1
