"""The text decoder of a SmolVLM-architecture model run at fixed shapes, for answers that never
depend on the batch. Imports torch.

Why: a floating-point reduction can round differently when the shape of the tensors around it
changes (a kernel is picked by shape; a softmax over more keys sums in other blocks). So every
query is computed at shapes that depend on the query alone, never on its batch companions:

* the prompt is right-padded to a bucket of ``PROMPT_BUCKET`` tokens (its own length rounded up),
  so the prompt pass of every row has the same length and the causal mask alone hides the padding;
* the KV cache of every sequence has a fixed length ``cache_len`` (the prompt bucket plus the most
  tokens an answer may take, rounded up to a bucket) and every attention reduces over all of it
  with a mask, whatever the number of tokens written so far;
* a decode pass feeds every sequence of the batch the same number of slots, 2 to ``feed_width``
  (what the batch has to feed; jump-forward grammar text fills several, longer text takes more
  passes); unused slots are padding whose keys are overwritten before any query can see them. A
  row's arithmetic does not depend on that width as long as it is at least 2 (attention over one
  query takes another kernel);
* every projection runs on at least ``MIN_ROWS`` rows (fewer are padded with zeros): on this CPU a
  product of 1 to 15 rows takes a kernel that rounds differently, while 16 to 4,096 rows agree bit
  for bit; attention runs per (row, head) over the fixed key length; the vision encoder sees every
  image of the batch at once, and its rows are independent of each other.

``tests/vehicle/test_batch_invariance.py`` checks the whole on the machine it runs on: 2,000
recorded queries, one at a time and in random batches, give identical answers and identical bytes
of every logit vector they were decided on.

The in-ego path uses the same code with a batch of one, so an ego with its own model and an ego
served by the planner service get identical answers (on one machine and device).

Shapes: B sequences, W fed tokens, D hidden size, H query heads, G key/value heads, Dh head size,
L cache length, V vocabulary.
"""
from __future__ import annotations

import copy

import torch
from torch.nn.functional import scaled_dot_product_attention as sdpa

PROMPT_BUCKET = 64  # tokens: prompt lengths are rounded up to a multiple of this
MIN_ROWS = 16       # a matrix product is computed on at least this many rows (see ``_linear``)


def bucket(n_tokens: int, size: int = PROMPT_BUCKET) -> int:
    """``n_tokens`` rounded up to a multiple of ``size`` (at least one bucket)."""
    return max(size, -(-int(n_tokens) // size) * size)


class FixedShapeDecoder:
    """The Llama text decoder and head of a loaded SmolVLM model, with a static KV cache.

    ``model`` is a ``SmolVLMForConditionalGeneration`` (its weights are used as they are, in place).
    """

    def __init__(self, model, max_new_tokens: int, feed_width: int):
        tm = model.model.text_model
        cfg = tm.config
        self.n_heads = int(cfg.num_attention_heads)
        self.n_kv = int(cfg.num_key_value_heads)
        self.head_dim = int(getattr(cfg, "head_dim", None) or cfg.hidden_size // cfg.num_attention_heads)
        self.eps = float(cfg.rms_norm_eps)
        self.max_new_tokens = int(max_new_tokens)
        self.feed_width = int(feed_width)
        self.embed = tm.embed_tokens.weight
        # the projections, q|k|v and gate|up each fused into one product (fewer, larger kernels)
        self.layers = []
        for layer in tm.layers:
            att, mlp = layer.self_attn, layer.mlp
            qkv = _Projection([att.q_proj, att.k_proj, att.v_proj])
            self.layers.append(dict(qkv=qkv, q=qkv.part(0), kv=qkv.part(1, 3), o=_Projection([att.o_proj]),
                                    gu=_Projection([mlp.gate_proj, mlp.up_proj]), down=_Projection([mlp.down_proj]),
                                    ln1=layer.input_layernorm.weight, ln2=layer.post_attention_layernorm.weight))
        self.norm = tm.norm.weight
        self.head = _Projection([model.lm_head])
        self.dtype = self.embed.dtype
        self.device = self.embed.device
        theta = _rope_theta(cfg)
        inv_freq = 1.0 / (theta ** (torch.arange(0, self.head_dim, 2, dtype=torch.float32, device=self.device)
                                    / self.head_dim))
        # the rotary table for every position the model has (built once: read-only afterwards,
        # so several threads may decode at once)
        self.max_positions = int(getattr(cfg, "max_position_embeddings", 2048))
        freqs = torch.arange(self.max_positions, dtype=torch.float32, device=self.device)[:, None] * inv_freq[None, :]
        emb = torch.cat((freqs, freqs), dim=-1)
        self._cos, self._sin = emb.cos().to(self.dtype), emb.sin().to(self.dtype)

    def with_limits(self, max_new_tokens: int) -> "FixedShapeDecoder":
        """The same decoder (the same weights, not copied) for another generation budget."""
        other = copy.copy(self)
        other.max_new_tokens = int(max_new_tokens)
        return other

    def cache_len(self, prompt_bucket: int) -> int:
        """Cache length (tokens) for a prompt bucket: room for the answer and one pass of padding;
        ValueError when that exceeds the model's positions."""
        n = bucket(prompt_bucket + self.max_new_tokens + self.feed_width)
        if n > self.max_positions:
            raise ValueError(f"a prompt of up to {prompt_bucket} tokens and {self.max_new_tokens} new tokens need "
                             f"{n} positions; the model has {self.max_positions}")
        return n

    def new_cache(self, batch: int, cache_len: int) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """Zeroed K and V per layer, each (B, G, L, Dh)."""
        shape = (batch, self.n_kv, cache_len, self.head_dim)
        return [(torch.zeros(shape, dtype=self.dtype, device=self.device),
                 torch.zeros(shape, dtype=self.dtype, device=self.device)) for _ in self.layers]

    def _rope(self, positions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """cos, sin (B, 1, W, Dh) of integer ``positions`` (B, W), from the table."""
        return self._cos[positions][:, None], self._sin[positions][:, None]

    def forward(self, hidden: torch.Tensor, positions: torch.Tensor, cache: list, out_slot: torch.Tensor,
                prefill: bool = False) -> torch.Tensor:
        """Run the decoder over ``hidden`` (B, W, D) at ``positions`` (B, W), writing every fed
        token's key and value into ``cache`` at its position; returns the final-normed state
        (B, D) of the fed slot ``out_slot`` (B,) of each row (the only one whose logits are used:
        the last layer computes its attention output and MLP for that slot alone).

        ``prefill``: the prompt pass (every row at positions 0..W-1): causal attention within the
        fed tokens. Otherwise a query attends to the cache positions at or before its own, over
        the whole cache length (masked), whatever the number of tokens written so far."""
        b, w, _ = hidden.shape
        cache_len = cache[0][0].shape[2]
        cos, sin = self._rope(positions)
        batch_rows = torch.arange(b, device=self.device)
        out_pos = positions[batch_rows, out_slot]  # (B,)
        keys_at = torch.arange(w if prefill else cache_len, device=self.device)
        mask = None if prefill else keys_at[None, None, None, :] <= positions[:, None, :, None]  # (B, 1, W, L)
        out_mask = keys_at[None, None, None, :] <= out_pos[:, None, None, None]  # (B, 1, 1, W or L)
        rows = batch_rows[:, None].expand(b, w)
        h = hidden
        last = len(self.layers) - 1
        q_width, kv_width = self.n_heads * self.head_dim, self.n_kv * self.head_dim
        for li, (p, (k_cache, v_cache)) in enumerate(zip(self.layers, cache)):
            x = _rms(h, p["ln1"], self.eps)
            if li == last:  # keys and values for every fed token, the query of the selected slot only
                kv = _linear(p["kv"], x)
                q = None
            else:
                qkv = _linear(p["qkv"], x)
                q, kv = qkv[..., :q_width], qkv[..., q_width:]
            k = kv[..., :kv_width].reshape(b, w, self.n_kv, self.head_dim).transpose(1, 2)
            v = kv[..., kv_width:].reshape(b, w, self.n_kv, self.head_dim).transpose(1, 2)
            k = k * cos + _rotate_half(k) * sin
            if prefill:
                k_cache[:, :, :w] = k
                v_cache[:, :, :w] = v
                keys, values = k, v
            else:  # write the fed tokens at their positions: cache[b, :, pos[b, j]] = k[b, :, j]
                k_cache[rows, :, positions] = k.transpose(1, 2)
                v_cache[rows, :, positions] = v.transpose(1, 2)
                keys, values = k_cache, v_cache
            if q is None:  # the selected slot only, from here on
                x = x[batch_rows, out_slot][:, None]
                h = h[batch_rows, out_slot][:, None]
                c, s_ = cos[batch_rows, :, out_slot][:, :, None], sin[batch_rows, :, out_slot][:, :, None]
                q = _linear(p["q"], x).view(b, 1, self.n_heads, self.head_dim).transpose(1, 2)
                q = q * c + _rotate_half(q) * s_
                att = sdpa(q, keys, values, attn_mask=out_mask, enable_gqa=True)
                width = 1
            else:
                q = q.reshape(b, w, self.n_heads, self.head_dim).transpose(1, 2)
                q = q * cos + _rotate_half(q) * sin
                if prefill:
                    att = sdpa(q, keys, values, is_causal=True, enable_gqa=True)
                else:
                    att = sdpa(q, keys, values, attn_mask=mask, enable_gqa=True)
                width = w
            h = h + _linear(p["o"], att.transpose(1, 2).reshape(b, width, -1))
            x = _rms(h, p["ln2"], self.eps)
            gate, up = _linear(p["gu"], x).chunk(2, dim=-1)
            h = h + _linear(p["down"], torch.nn.functional.silu(gate) * up)
        return _rms(h, self.norm, self.eps)[:, 0]

    def logits(self, states: torch.Tensor) -> torch.Tensor:
        """Next-token logits (B, V) of final-normed states (B, D), as float32."""
        return _linear(self.head, states).float()

    def embed_ids(self, ids: torch.Tensor) -> torch.Tensor:
        """Token embeddings (B, W, D) of ids (B, W)."""
        return self.embed[ids]


class _Projection:
    """Bias-free linear layers applied as one: their weights stacked into one (N, K) matrix, or,
    for other modules (dynamically quantized ones), each applied and the outputs concatenated."""

    def __init__(self, modules: list, weight: torch.Tensor | None = None, sizes: list | None = None):
        self.modules = modules
        self.sizes = sizes or [int(m.out_features) for m in modules]
        plain = all(type(m) is torch.nn.Linear and m.bias is None for m in modules)
        if weight is None and plain:
            with torch.no_grad():  # a copy of the current weights (a runner is made again after training steps)
                weight = torch.cat([m.weight for m in modules])
        self.weight = weight

    def part(self, start: int, stop: int | None = None) -> "_Projection":
        """The projection of modules ``start:stop`` (a view of the stacked weights)."""
        stop = start + 1 if stop is None else stop
        lo, hi = sum(self.sizes[:start]), sum(self.sizes[:stop])
        return _Projection(self.modules[start:stop], None if self.weight is None else self.weight[lo:hi],
                           self.sizes[start:stop])

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        if self.weight is not None:
            return torch.nn.functional.linear(x, self.weight)
        outs = [m(x) for m in self.modules]
        return outs[0] if len(outs) == 1 else torch.cat(outs, dim=-1)


def _linear(module, x: torch.Tensor) -> torch.Tensor:
    """``module(x)`` for x (..., K), computed on at least ``MIN_ROWS`` rows: a matrix product of
    fewer rows takes another kernel whose sums round differently (measured on this CPU: 1 to 15
    rows differ from 16 or more; 16 to 4,096 rows agree bit for bit), so few rows are padded with
    zeros to that many."""
    rows = x.numel() // x.shape[-1]
    if rows >= MIN_ROWS:
        return module(x)
    flat = x.reshape(rows, x.shape[-1])
    padded = torch.cat((flat, flat.new_zeros((MIN_ROWS - rows, flat.shape[1]))))
    return module(padded)[:rows].reshape(*x.shape[:-1], -1)


def _rms(x: torch.Tensor, weight: torch.Tensor, eps: float) -> torch.Tensor:
    """Llama's RMS norm (computed in float32, as the reference does)."""
    xf = x.float()
    xf = xf * torch.rsqrt(xf.pow(2).mean(-1, keepdim=True) + eps)
    return weight * xf.to(x.dtype)


def _rotate_half(x: torch.Tensor) -> torch.Tensor:
    half = x.shape[-1] // 2
    return torch.cat((-x[..., half:], x[..., :half]), dim=-1)


def _rope_theta(cfg) -> float:
    params = getattr(cfg, "rope_parameters", None) or {}
    if params.get("rope_type", "default") != "default":
        raise ValueError(f"rope type '{params.get('rope_type')}' is not supported by the fixed-shape decoder")
    return float(params.get("rope_theta", getattr(cfg, "rope_theta", 10000.0)))
