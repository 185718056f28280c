"""V2X channel model, per sender -> receiver link: range cut-off, latency with jitter, loss.

Loss is Bernoulli (probability ``loss_p`` per message) or Gilbert-Elliott: a two-state Markov
chain per link (good/bad, transition probabilities per message) with a loss probability in each
state, which produces bursts. A termination DENM (the RSU's word that its hazard is gone) may be
lost on top of that with ``termination_loss_p``, from a stream of its own per link, so that the
other messages meet the same fate as without it. Every random draw comes from a generator seeded by
``(episode seed, sender, receiver)``, so delivery is deterministic per seed. Pure numpy.
"""
from __future__ import annotations

import heapq
from dataclasses import dataclass, field
from typing import Any

from react_cosim.scenario.settings import ChannelSettings
from react_cosim.wire import denm
from react_cosim.world.seeds import rng_for


@dataclass
class LinkStats:
    """Per link: ``sent`` = ``out_of_range`` + ``lost`` + ``delivered`` + still in flight or
    addressed to a receiver that had left (``undelivered``)."""

    sent: int = 0
    out_of_range: int = 0
    lost: int = 0
    delivered: int = 0
    latencies_s: list = field(default_factory=list)


class Channel:
    """Queues transmissions and releases them at their delivery time. ``per_sender``: the settings
    of senders that have their own (an RSU's ``channel``); every other sender uses ``spec``."""

    def __init__(self, spec: ChannelSettings, seed: int, per_sender: dict[str, ChannelSettings] | None = None):
        self.spec = spec
        self.per_sender = dict(per_sender or {})
        self.seed = seed
        self._rngs: dict = {}
        self._bad: dict = {}
        self._term_rngs: dict = {}
        self._queue: list = []  # (deliver_t, counter, receiver, payload)
        self._n = 0
        self.stats: dict[tuple[str, str], LinkStats] = {}

    def _rng(self, link):
        if link not in self._rngs:
            self._rngs[link] = rng_for(self.seed, f"v2x:{link[0]}->{link[1]}")
            self._bad[link] = False
        return self._rngs[link]

    def transmit(self, t_s: float, sender: str, receiver: str, distance_m: float, range_m: float,
                 payload: bytes) -> bool:
        """Send one message on a link; True when it is on its way (in range and not lost)."""
        link = (sender, receiver)
        st = self.stats.setdefault(link, LinkStats())
        st.sent += 1
        if distance_m > range_m:
            st.out_of_range += 1
            return False
        rng = self._rng(link)
        u_loss, u_state, jitter = float(rng.random()), float(rng.random()), float(rng.normal(0.0, 1.0))
        sp = self.per_sender.get(sender, self.spec)
        if sp.loss_model == "gilbert_elliott":
            bad = self._bad[link]
            p = sp.ge_loss_bad if bad else sp.ge_loss_good
            self._bad[link] = (u_state >= sp.ge_p_bad_to_good) if bad else (u_state < sp.ge_p_good_to_bad)
        else:
            p = sp.loss_p
        if u_loss < p or self._termination_lost(link, sp, payload):
            st.lost += 1
            return False
        latency = max(0.0, sp.latency_s + sp.jitter_s * jitter)
        self._n += 1
        heapq.heappush(self._queue, (t_s + latency, self._n, sender, receiver, payload, latency))
        return True

    def _termination_lost(self, link: tuple[str, str], sp: ChannelSettings, payload: bytes) -> bool:
        """Whether ``payload``, when it is a termination DENM, is lost (``termination_loss_p``);
        drawn from the link's own termination stream, only where that probability is set."""
        if sp.termination_loss_p <= 0.0:
            return False
        try:
            if not denm.decode(payload).body["termination"]:
                return False
        except denm.DenmError:
            return False
        if link not in self._term_rngs:
            self._term_rngs[link] = rng_for(self.seed, f"v2x-termination:{link[0]}->{link[1]}")
        return float(self._term_rngs[link].random()) < sp.termination_loss_p

    def due(self, t_s: float, receivers: set[str] | None = None) -> dict[str, list[bytes]]:
        """Messages whose delivery time is <= t_s, by receiver, in delivery order. Messages for a
        receiver not in ``receivers`` (it has left the road) are dropped, not delivered."""
        out: dict[str, list[bytes]] = {}
        while self._queue and self._queue[0][0] <= t_s + 1e-9:
            _, _, sender, receiver, payload, latency = heapq.heappop(self._queue)
            if receivers is not None and receiver not in receivers:
                continue
            st = self.stats[(sender, receiver)]
            st.delivered += 1
            st.latencies_s.append(latency)
            out.setdefault(receiver, []).append(payload)
        return out

    def totals(self, senders: set[str] | None = None, receiver: str | None = None) -> dict:
        """Summed stats over links (optionally only from the given senders, to one receiver)."""
        tot: dict[str, Any] = {"sent": 0, "out_of_range": 0, "lost": 0, "delivered": 0, "undelivered": 0}
        lat = []
        for (snd, rcv), st in self.stats.items():
            if (senders is not None and snd not in senders) or (receiver is not None and rcv != receiver):
                continue
            tot["sent"] += st.sent
            tot["out_of_range"] += st.out_of_range
            tot["lost"] += st.lost
            tot["delivered"] += st.delivered
            tot["undelivered"] += st.sent - st.out_of_range - st.lost - st.delivered
            lat.extend(st.latencies_s)
        tot["latency_s_mean"] = round(sum(lat) / len(lat), 6) if lat else None
        return tot
