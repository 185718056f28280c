"""Batched greedy decoding under the answer grammar, at fixed shapes (``fixed_shape``). Imports torch.

``generate_batch(runner, queries)`` answers B queries (prompt text, BEV pair) together: one prompt
pass over the B right-padded prompts and their images, then decode passes that each feed every
unfinished sequence ``feed_width`` tokens, with a grammar state per sequence. A sequence's answer
is the same whatever the other queries of the batch are and however many there are (see
``fixed_shape``): the in-ego path calls it with one query, the planner service with many.

Per sequence: the reasoning line (at most ``max_reason_tokens`` words, greedy over the reasoning
vocabulary, ended by a newline), then the answer, greedy over the tokens the grammar allows; text
the grammar forces is fed without a decision of its own (jump-forward), several tokens in one pass.
"""
from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from react_cosim.vehicle.vlm import chat, fixed_shape


@dataclass
class _Sequence:
    """One query's decoding state."""

    length: int                      # tokens in the cache so far (prompt included)
    text_ids: list = field(default_factory=list)
    pending: list = field(default_factory=list)  # tokens chosen or forced but not yet fed
    reasoning: bool = True
    n_reason: int = 0
    state: object = None
    done: bool = False
    digest: Any = None                # hashlib object over every logit vector decided on (or None)


@dataclass(frozen=True)
class Answer:
    """One query's answer: the text (end-of-utterance included), the tokens generated and the
    wall time of the batch that answered it (ms)."""

    text: str
    n_tokens: int
    wall_ms: float
    logits_sha256: str = ""  # with ``digests``: SHA-256 over the bytes of every logit vector decided on


def _choose(runner, seq: _Sequence, logits: torch.Tensor) -> None:
    """Pick the next token from ``logits`` (V,) under the grammar; queue it and what it forces."""
    table, opts = runner.table, runner.opts
    if seq.digest is not None:
        seq.digest.update(logits.cpu().numpy().tobytes())
    if seq.reasoning:
        if seq.n_reason >= opts.max_reason_tokens:
            tok = table.newline_ids[0]
        else:
            tok = int(torch.argmax(logits + runner._reason_mask))
        seq.n_reason += 1
        feed = [tok]
        if tok in table.newline_ids:
            seq.reasoning = False
    else:
        allowed = runner._allowed_tensor(seq.state)
        tok = int(allowed[torch.argmax(logits[allowed])])
        feed = [tok]
        if tok == table.eos_id:
            seq.text_ids.append(tok)
            seq.done = True
            return
        seq.state = table.advance(seq.state, tok)
    if not seq.reasoning:  # jump forward over tokens the grammar forces
        while (nxt := table.forced(seq.state)) is not None:
            feed.append(nxt)
            seq.state = table.advance(seq.state, nxt)
    seq.text_ids.extend(feed)
    if not seq.reasoning and table.automaton.is_final(seq.state):
        seq.text_ids.append(table.eos_id)
        seq.done = True
        return
    if len(seq.text_ids) >= opts.max_new_tokens:
        seq.done = True
        return
    seq.pending = feed


def prompt_ids(runner, prompt: str) -> list[int]:
    """Token ids of the chat text up to ``Assistant:``, image tokens included."""
    return runner.tokenizer(chat.user_text(prompt, runner.seq_len), add_special_tokens=False)["input_ids"]


@torch.inference_mode()
def generate_batch(runner, queries: list[tuple[str, np.ndarray]], digests: bool = False) -> list[Answer]:
    """Answers to ``queries`` [(prompt text, BEV pair (2, S, S, 3) uint8)], in order. Queries of
    different prompt buckets are answered in separate groups (each at its own shapes).
    ``digests``: also hash every logit vector each answer was decided on (to prove bit-identity)."""
    t0 = time.perf_counter()
    ids = [prompt_ids(runner, p) for p, _ in queries]
    groups: dict[int, list[int]] = {}
    for i, row in enumerate(ids):
        groups.setdefault(fixed_shape.bucket(len(row)), []).append(i)
    texts: list = [None] * len(queries)
    for p_len, members in sorted(groups.items()):
        out = _generate_group(runner, [ids[i] for i in members], [queries[i][1] for i in members], p_len, digests)
        for i, answer in zip(members, out):
            texts[i] = answer
    wall_ms = (time.perf_counter() - t0) * 1e3
    strings = runner.table.token_strings
    return [Answer("".join(strings[t] for t in s.text_ids), len(s.text_ids), wall_ms,
                   s.digest.hexdigest() if s.digest is not None else "") for s in texts]


def _generate_group(runner, ids: list[list[int]], bevs: list, p_len: int, digests: bool) -> list[_Sequence]:
    """The finished decoding state of each query of one prompt bucket ``p_len``."""
    dec: fixed_shape.FixedShapeDecoder = runner.decoder
    dev = dec.device
    b = len(ids)
    n_tok = len(runner.table.token_strings)  # a model's vocabulary may be padded beyond the tokenizer's
    lengths = [len(r) for r in ids]
    padded = torch.full((b, p_len), runner.pad_id, dtype=torch.long, device=dev)
    for i, row in enumerate(ids):
        padded[i, :len(row)] = torch.tensor(row, dtype=torch.long)
    hidden = dec.embed_ids(padded)
    feats = runner.image_features(bevs)  # (B * images, seq_len, D)
    image_at = padded == runner.image_id
    hidden[image_at] = feats.reshape(-1, feats.shape[-1]).to(hidden.dtype)
    cache = dec.new_cache(b, dec.cache_len(p_len))
    positions = torch.arange(p_len, device=dev)[None, :].expand(b, p_len)
    last = dec.forward(hidden, positions, cache, torch.tensor(lengths, device=dev) - 1, prefill=True)
    logits = dec.logits(last)[:, :n_tok]
    seqs = [_Sequence(length=n, state=runner.table.automaton.start, digest=hashlib.sha256() if digests else None)
            for n in lengths]
    active = list(range(b))  # sequence index of each cache row
    for r, i in enumerate(active):
        _choose(runner, seqs[i], logits[r])
    while True:
        keep = [r for r, i in enumerate(active) if not seqs[i].done]
        if not keep:
            break
        if len(keep) < len(active):  # finished rows leave the cache
            index = torch.tensor(keep, dtype=torch.long, device=dev)
            cache = [(k.index_select(0, index), v.index_select(0, index)) for k, v in cache]
            active = [active[r] for r in keep]
        n = len(active)
        # the pass width follows the tokens to feed, but is never 1: attention over a single query
        # takes another kernel than over two or more, which rounds differently
        width = max(2, min(dec.feed_width, max(len(seqs[i].pending) for i in active)))
        feed = torch.full((n, width), runner.pad_id, dtype=torch.long, device=dev)
        pos = torch.empty((n, width), dtype=torch.long, device=dev)
        last_slot = []
        for r, i in enumerate(active):
            s = seqs[i]
            now, s.pending = s.pending[:width], s.pending[width:]
            feed[r, :len(now)] = torch.tensor(now, dtype=torch.long)
            pos[r] = torch.arange(s.length, s.length + width)
            s.length += len(now)
            last_slot.append(len(now) - 1)
        states = dec.forward(dec.embed_ids(feed), pos, cache, torch.tensor(last_slot, device=dev))
        logits = dec.logits(states)[:, :n_tok]
        for r, i in enumerate(active):
            if not seqs[i].pending:  # a sequence with text still to feed decides nothing yet
                _choose(runner, seqs[i], logits[r])
    return seqs
