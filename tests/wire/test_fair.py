"""The planner service's fair backlog: round robin over clients, bounded per client and in all."""
import threading

import pytest
from hypothesis import given
from hypothesis import strategies as st

from react_cosim.wire.fair import FairBacklog


def test_a_client_behind_a_flooding_one_is_served_next():
    q = FairBacklog(per_client=32, total=1024)
    for i in range(32):
        assert q.put("mallory", ("mallory", i)) == ""
    assert q.put("mallory", ("mallory", 32)) == "client_backlog"  # its share is full; others still have room
    assert q.put("ego0", ("ego0", 0)) == ""
    assert q.get(0) == ("mallory", 0)
    assert q.get(0) == ("ego0", 0)  # first in first out would have served it after 31 more of mallory's
    assert q.qsize() == 31 and q.clients() == 1


def test_the_total_bound_holds_across_clients():
    q = FairBacklog(per_client=2, total=3)
    assert [q.put(c, c) for c in "abcd"] == ["", "", "", "queue_full"]
    assert [q.get(0) for _ in range(4)] == ["a", "b", "c", None]


def test_get_waits_for_an_item_from_another_thread_and_times_out_when_none_comes():
    q = FairBacklog(per_client=1, total=1)
    assert q.get(0.05) is None
    t = threading.Timer(0.05, lambda: q.put("a", 1))
    t.start()
    assert q.get(30) == 1
    t.join()


def test_bounds_must_be_positive():
    with pytest.raises(ValueError, match="at least 1"):
        FairBacklog(per_client=0, total=4)


@given(st.lists(st.sampled_from("abcd"), max_size=60))
def test_each_client_gets_its_items_in_order_and_no_client_waits_more_than_one_turn_per_other(puts):
    q = FairBacklog(per_client=8, total=20)
    queued = [(c, i) for i, c in enumerate(puts) if q.put(c, (c, i)) == ""]
    assert q.qsize() == len(queued) <= 20
    taken = [q.get(0) for _ in range(len(queued))]
    assert q.get(0) is None and sorted(taken) == sorted(queued)
    for c in set(puts):
        mine = [t for t in taken if t[0] == c]
        assert mine == [t for t in queued if t[0] == c]  # a client's own order is kept
        first = taken.index(mine[0]) if mine else 0
        assert first < len({t[0] for t in queued})  # every waiting client is served within the first round
