"""A bounded queue that is fair between clients (pure logic, no Zenoh).

The planner service queues the authentic queries of every ego that asks it. In one first-in
first-out queue a single client that sends queries faster than the model answers them (a buggy
ego, or whoever holds a stolen service secret) fills the queue, and every other client's query
waits behind its whole backlog or is dropped at overflow. Here each client has its own backlog of
at most ``per_client`` items, and ``get`` takes the oldest item of each waiting client in turn
(round robin over clients, in the order they started waiting), so a query waits behind at most one
item per other client for each of its own queued before it.

A client id is whatever the queue's user says it is; for the planner service it is signed with
the service secret, so a holder of that secret can still pose as many clients. Fairness bounds
what one client id can take, not what a secret holder can.
"""
from __future__ import annotations

import threading
import time
from collections import OrderedDict, deque


class FairBacklog:
    """Items queued per client (``put``), taken round robin over clients (``get``).

    ``per_client``: the most items one client may have waiting; ``total``: the most items waiting
    in all. Thread-safe: ``put`` may run on one thread while ``get`` runs on others.
    """

    def __init__(self, per_client: int, total: int):
        if per_client < 1 or total < 1:
            raise ValueError(f"per_client {per_client}, total {total}: expected at least 1")
        self.per_client = int(per_client)
        self.total = int(total)
        self._waiting: OrderedDict[str, deque[object]] = OrderedDict()
        self._size = 0
        self._ready = threading.Condition()

    def put(self, client: str, item: object) -> str:
        """Queue ``item`` for ``client``: "" when queued, else why not ("client_backlog": that
        client has ``per_client`` items waiting; "queue_full": ``total`` items wait in all)."""
        with self._ready:
            mine = self._waiting.get(client)
            if mine is not None and len(mine) >= self.per_client:
                return "client_backlog"
            if self._size >= self.total:
                return "queue_full"
            if mine is None:
                mine = self._waiting[client] = deque()
            mine.append(item)
            self._size += 1
            self._ready.notify()
            return ""

    def get(self, timeout_s: float | None) -> object | None:
        """The next item in round-robin order, waiting up to ``timeout_s`` (s; None waits for
        ever); None when nothing came. The client served goes to the back of the order."""
        deadline = None if timeout_s is None else time.monotonic() + max(0.0, timeout_s)
        with self._ready:
            while not self._size:
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    return None
                self._ready.wait(left)
            client, mine = next(iter(self._waiting.items()))
            item: object = mine.popleft()
            self._size -= 1
            if mine:
                self._waiting.move_to_end(client)
            else:
                del self._waiting[client]
            return item

    def qsize(self) -> int:
        """How many items wait, over all clients."""
        with self._ready:
            return self._size

    def clients(self) -> int:
        """How many clients have items waiting."""
        with self._ready:
            return len(self._waiting)
