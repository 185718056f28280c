"""The planner service (``react-cosim planner-server``): one process holds the VLM and answers the
REACT queries of every ego that connects, in batches. Imports torch (through ``model``).

Dynamic batching: the loop takes the oldest query, then whatever else arrives within
``max_wait_ms`` up to ``max_batch`` queries, and answers them with one batched, grammar-constrained
decode (``decode.generate_batch``). Each answer is the same as the query would get alone (fixed
shapes, ``fixed_shape``), so how queries happen to be batched never changes a result.

Fairness: waiting queries are taken round robin over clients, at most ``PER_CLIENT_BACKLOG`` per
client (``wire.fair``), so a client that floods the service (a buggy ego, a stolen secret) delays
another client's query by at most one batch slot per turn and cannot fill the queue.

Trust: a query must carry a MAC made with the service secret and a ``seq`` above that client's
last one; others are dropped and counted. Answers are signed the same way. A query that expects
another model, dtype or attention is refused with an error answer (the client stops its episode
with that message). Readiness: the model is loaded and warmed up (one batch of one and one full
batch) before the liveliness token is declared; the token is the service's liveness.
"""
from __future__ import annotations

import dataclasses
import sys
import threading
import time
from collections import Counter
from pathlib import Path

import numpy as np

from react_cosim.scenario.settings import VlmSettings
from react_cosim.vehicle.vlm import model as vm
from react_cosim.vehicle.vlm.client import ServiceInfo, want_of
from react_cosim.vehicle.vlm.paths import resolve_model_dir, weights_sha256
from react_cosim.wire import auth, keys, planner_wire, zsession

DEFAULT_MAX_BATCH = 16
DEFAULT_MAX_WAIT_MS = 5.0
PER_CLIENT_BACKLOG = 32  # queries one client may have waiting (an ego has one at a time; more are dropped)
MAX_VARIANTS = 8  # distinct decoding limits (generation budget, reasoning words, residuals) served at once


class PlannerService:
    """A loaded model and its batching loop (``serve``); ``answer`` is the transport-free core."""

    def __init__(self, opts: VlmSettings, max_batch: int = DEFAULT_MAX_BATCH, max_wait_ms: float = DEFAULT_MAX_WAIT_MS,
                 workers: int = 1):
        if opts.dtype == "int8":
            raise ValueError("the planner service needs dtype fp32 or bf16: int8 dynamic quantization scales "
                             "activations per batch, so an answer would depend on its batch")
        problem = vm.device_problem(opts.device)
        if problem:
            raise ValueError(problem)
        if max_batch < 1 or workers < 1:
            raise ValueError(f"max batch {max_batch}, workers {workers}: expected at least 1")
        self.workers = int(workers)
        self._lock = threading.Lock()
        self.opts = opts
        self.max_batch = int(max_batch)
        self.per_client_backlog = max(PER_CLIENT_BACKLOG, self.max_batch)
        self.max_wait_s = max(0.0, float(max_wait_ms)) / 1e3
        self.model_dir = resolve_model_dir(opts.model)
        self.model_sha256 = weights_sha256(self.model_dir)
        self.base = vm.get_runner(opts)
        self._runners: dict = {}
        self.threads = vm.intra_op_threads()
        self.served_by = {"model_sha256": self.model_sha256, "device": vm.device_name(opts.device),
                          "threads": self.threads, "workers": self.workers, "max_batch": self.max_batch}
        self.stats: Counter = Counter()
        self.batch_sizes: Counter = Counter()

    def runner_for(self, want: dict) -> "vm.VlmRunner":
        """The runner for a query's expectations (decoding limits may differ per query; model,
        dtype and attention must be the service's own); ValueError when they cannot be served."""
        for key, mine in (("model_sha256", self.model_sha256), ("dtype", self.opts.dtype), ("attn", self.opts.attn)):
            if want.get(key) != mine:
                raise ValueError(f"the query expects {key} {want.get(key)!r}; this service runs {mine!r} "
                                 f"({self.model_dir})")
        try:
            limits = (int(want["max_new_tokens"]), int(want["max_reason_tokens"]), int(want["m_residuals"]))
        except (KeyError, TypeError, ValueError):
            raise ValueError("the query's decoding limits are missing or not integers") from None
        if not (8 <= limits[0] <= 1024 and 0 <= limits[1] <= 256 and 1 <= limits[2] <= 32):
            raise ValueError(f"decoding limits {limits} out of range")
        with self._lock:
            runner = self._runners.get(limits)
            if runner is None:
                if len(self._runners) >= MAX_VARIANTS:
                    raise ValueError(f"this service serves at most {MAX_VARIANTS} sets of decoding limits at once")
                opts = dataclasses.replace(self.opts, max_new_tokens=limits[0], max_reason_tokens=limits[1])
                runner = vm.VlmRunner(self.base.model, self.base.tokenizer, opts, limits[2], self.model_dir,
                                      shared=self.base)
                self._runners[limits] = runner
        return runner

    def warm_up(self, bev_px: int = 64) -> None:
        """One query alone and one full batch (allocations, kernel choice) before readiness."""
        runner = self.runner_for(want_of(self.opts, 6, self.model_sha256))
        pair = np.zeros((2, bev_px, bev_px, 3), dtype=np.uint8)
        runner.generate_many([("warm up", pair)])
        runner.generate_many([("warm up", pair)] * self.max_batch)

    def answer(self, queries: list[planner_wire.Query]) -> list[tuple[str, int, str]]:
        """(text, tokens, error) per query, batching the queries that share a runner."""
        out: list = [None] * len(queries)
        groups: dict = {}
        for i, q in enumerate(queries):
            try:
                groups.setdefault(id(r := self.runner_for(q.want)), (r, []))[1].append(i)
            except ValueError as exc:
                out[i] = ("", 0, str(exc))
        for runner, members in groups.values():
            try:
                answers = runner.generate_many([(queries[i].prompt, queries[i].bev_pair) for i in members])
            except Exception as exc:  # a query the model cannot take (too long, bad image): refuse the batch
                reason = " ".join(f"{type(exc).__name__}: {exc}".split())[:300]
                for i in members:
                    out[i] = ("", 0, f"the model could not answer: {reason}")
                continue
            for i, a in zip(members, answers):
                out[i] = (a.text, a.n_tokens, "")
        return out

    def serve(self, session, info: ServiceInfo, stop: threading.Event, on_ready=None) -> None:
        """Answer queries on ``info``'s key until ``stop`` is set. The liveliness token is declared
        once the queryable is, then ``on_ready()`` is called."""
        guards: dict = {}
        qa = zsession.Queryable(session, keys.planner_query(info.service_id),
                                accept=lambda payload: self._accept(payload, info, guards),
                                client_of=lambda q: q.client, per_client=self.per_client_backlog)
        token = zsession.declare_token(session, keys.planner_alive(info.service_id))
        if on_ready is not None:
            on_ready()
        threads = [threading.Thread(target=self._batch_loop, args=(qa, info, stop, i), daemon=True,
                                    name=f"batcher-{i}") for i in range(self.workers)]
        try:
            for t in threads:
                t.start()
            while not stop.is_set():
                stop.wait(0.2)
        finally:
            stop.set()
            for t in threads:
                t.join()
            token.undeclare()
            qa.close()
            for why, n in qa.dropped.items():
                self.stats["dropped_" + why] = n

    def _accept(self, payload: bytes, info: ServiceInfo, guards: dict):
        """A query checked on Zenoh's thread as it arrives: the decoded query, or None (dropped and
        counted) when it is malformed, forged or replayed."""
        try:
            return planner_wire.decode_query(payload, info.secret, info.service_id, guards)
        except (planner_wire.WireError, auth.AuthError) as exc:
            with self._lock:
                self.stats["dropped_" + auth.drop_reason(exc)] += 1
            return None
        finally:
            if len(guards) > 100_000:  # a bounded memory of clients: forget them all; a query replayed
                guards.clear()         # after that is answered once more (costs CPU; signed for its client)

    def _batch_loop(self, qa, info: ServiceInfo, stop: threading.Event, index: int) -> None:
        """One batching worker: the oldest query, then whatever else comes within the wait, up to
        the max batch; answered together. Several workers decode in parallel (torch releases the
        GIL), each with the same intra-op thread count, so their answers are the same. Workers
        after the first start a batch only when half a batch is waiting: under light load one
        worker gathers everything (larger batches cost less per query)."""
        while not stop.is_set():
            if index > 0 and qa.queue.qsize() < max(1, self.max_batch // 2):
                time.sleep(0.002)
                continue
            first = qa.get(0.2)
            if first is None:
                continue
            batch = [first]
            deadline = time.monotonic() + self.max_wait_s
            while len(batch) < self.max_batch:
                item = qa.get(max(0.0, deadline - time.monotonic()))
                if item is None:
                    break
                batch.append(item)
            self._answer_batch(batch, info)

    def _answer_batch(self, batch: list, info: ServiceInfo) -> None:
        good = [q for q, _ in batch]
        pending = [reply for _, reply in batch]
        answers = self.answer(good)
        with self._lock:
            self.batch_sizes[len(good)] += 1
            for _, _, error in answers:
                self.stats["answered" if not error else "refused"] += 1
        for q, reply, (text, n, error) in zip(good, pending, answers):
            try:
                reply.reply(planner_wire.encode_answer(info.secret, info.service_id, q, text, n, self.served_by, error))
            except Exception:  # the client went away meanwhile: nothing to answer
                with self._lock:
                    self.stats["reply_failed"] += 1

    def summary(self) -> dict:
        """Counts: answered, refused, dropped (by reason), batches by size."""
        return {**dict(sorted(self.stats.items())), "batches": sum(self.batch_sizes.values()),
                "batch_sizes": {str(k): v for k, v in sorted(self.batch_sizes.items())}, **self.served_by}


def main(opts: VlmSettings, info: ServiceInfo, max_batch: int, max_wait_ms: float, allow_remote: bool = False,
         stats_file: Path | None = None, announce=print, stop: threading.Event | None = None, workers: int = 1) -> int:
    """Load, warm up, listen on ``info.endpoint`` and serve until ``stop`` (or Ctrl-C / SIGTERM)."""
    import json  # noqa: PLC0415
    import signal  # noqa: PLC0415

    t0 = time.perf_counter()
    service = PlannerService(opts, max_batch, max_wait_ms, workers)
    service.warm_up()
    session = zsession.open_session(listen=[info.endpoint], allow_remote=allow_remote)
    stop = stop or threading.Event()
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, lambda *_: stop.set())

    def ready() -> None:
        announce(f"ready {info.endpoint} {info.service_id} model {service.model_dir} ({service.model_sha256[:12]}) "
                 f"device {service.served_by['device']} threads {service.threads} workers {workers} max batch {max_batch} "
                 f"in {time.perf_counter() - t0:.1f} s")

    try:
        service.serve(session, info, stop, on_ready=ready)
    except KeyboardInterrupt:
        pass
    finally:
        zsession.close_all(session, [])
        summary = service.summary()
        dropped = {k[len("dropped_"):]: v for k, v in summary.items() if k.startswith("dropped_")}
        n_batches = summary["batches"]
        print(f"planner service: answered {summary.get('answered', 0)} in {n_batches} batch(es) (mean "
              f"{summary.get('answered', 0) / max(1, n_batches):.1f}), refused {summary.get('refused', 0)}, dropped "
              f"{sum(dropped.values())} {dropped if dropped else ''}".rstrip(), file=sys.stderr, flush=True)
        if stats_file is not None:
            Path(stats_file).write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    return 0
