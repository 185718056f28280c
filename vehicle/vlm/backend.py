"""``--planner vlm``: the REACT backend that asks a SmolVLM-architecture model for the residuals.

It imports torch / transformers (through ``model``) only when the ego runs the model itself; with
a planner service configured (``react_cosim.vehicle.vlm.client``) it asks the service instead. Per query: the
aligned prompt (``react_cosim.vehicle.react.prompt``, variant from the options) and the BEV pair (2, S, S, 3) go to
the model; its grammar-constrained answer is parsed strictly; an unusable answer falls back to the
nominal plan (``None``) and is counted in ``format_failures``. An answer that parses but lacks the
reasoning line the prompt asks for (no line, or a blank one, before the residuals) is used as it
is and counted apart, in ``answers_without_reasoning``.
"""
from __future__ import annotations

from typing import Protocol

import numpy as np

from react_cosim.scenario.settings import VlmSettings
from react_cosim.vehicle.react import prompt
from react_cosim.vehicle.vlm import chat, client
from react_cosim.vehicle.vlm.paths import resolve_model_dir, weights_sha256


class _Generates(Protocol):
    """What answers a REACT query: the in-ego runner or the planner-service client."""

    def generate(self, prompt: str, bev_pair: np.ndarray) -> tuple[str, int, float]:
        """(answer text, generated tokens, wall ms) for one query."""


class VlmPlanner:
    """The ``vlm`` backend (see the module docstring)."""

    name = "vlm"
    latency_s = 0.1  # sim-time latency by default: the shipped model's p50 (about 37 ms, 1 thread) rounded up to a step
    needs_bev = True

    def __init__(self, options: VlmSettings, m_residuals: int):
        self.opts = options
        self.m = m_residuals
        service = client.configured()
        if service is not None:
            sha = weights_sha256(resolve_model_dir(self.opts.model))
            self.runner: _Generates = client.get_client(service, client.want_of(self.opts, m_residuals, sha))
        else:
            from react_cosim.vehicle.vlm import model as vm  # noqa: PLC0415 - torch only for a model of its own

            self.runner = vm.get_runner(self.opts, m_residuals)
        self.format_failures = 0
        self.answers_without_reasoning = 0  # parsed answers with no (or a blank) reasoning line
        self.reason = ""
        self.last_text = ""
        self.last_tokens = 0

    def residuals(self, ctx: prompt.Context, st) -> list[tuple[float, float]] | None:
        """The model's residuals (dx, dy) in m, ego frame, for one query; None (counted as a format failure) when unusable."""
        text, n_tokens, _ = self.runner.generate(prompt.build(ctx, self.opts.prompt), st.bev_pair)
        pairs = chat.answer_residuals(text, self.m)
        self.last_text, self.last_tokens = text, n_tokens
        self.reason = text.split("\n", 1)[0] if "\n" in text else ""
        if pairs is None:
            self.format_failures += 1
        elif not self.reason.strip():
            self.answers_without_reasoning += 1
        return pairs
