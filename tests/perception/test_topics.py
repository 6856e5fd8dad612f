"""The flight TopicBus: exact topics, one-level wildcards, isolation of a failing subscriber."""

import pytest

from flight.topics import TopicBus


def test_exact_and_wildcard_delivery():
    bus = TopicBus()
    exact, wild = [], []
    bus.subscribe("scene/upsert", exact.append)
    bus.subscribe("scene/*", wild.append)
    assert bus.publish("scene/upsert", 1) == 2
    assert bus.publish("scene/remove", "ctb") == 1
    assert bus.publish("scene/a/b", 3) == 0  # '*' is one level only
    assert bus.publish("scenes", 4) == 0
    assert exact == [1] and wild == [1, "ctb"]


def test_failing_subscriber_does_not_stop_others_and_unsubscribe():
    bus = TopicBus()
    got = []

    def bad(_msg):
        raise RuntimeError("boom")

    bus.subscribe("markers", bad)
    sub = bus.subscribe("markers", got.append)
    bus.publish("markers", "m1")
    assert got == ["m1"] and bus.errors == 1
    bus.unsubscribe(sub)
    bus.publish("markers", "m2")
    assert got == ["m1"]


@pytest.mark.parametrize("pattern", ["", "a//b", "a*/b", "*/x", "a/b*"])
def test_bad_patterns_refused(pattern):
    with pytest.raises(ValueError):
        TopicBus().subscribe(pattern, print)


def test_cannot_publish_on_a_pattern():
    with pytest.raises(ValueError):
        TopicBus().publish("scene/*", 1)
