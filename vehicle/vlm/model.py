"""SmolVLM-architecture models for the VLM planner: presets, tokenizer, image processor, loading
and grammar-constrained greedy decoding. Imports torch and transformers (set ``HF_HUB_OFFLINE=1``
before importing this module on a machine without hub access).

A model directory is what ``save_pretrained`` writes: ``config.json``, ``model.safetensors``, the
tokenizer files and ``preprocessor_config.json``. ``load_model`` accepts any such directory,
including a local copy of HuggingFaceTB/SmolVLM2-500M-Video-Instruct; image splitting is always
off (one 64-token image per BEV for the 500M model instead of 17 tiles and 1,088 tokens).
"""
from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402
from transformers import (  # noqa: E402
    AutoModelForImageTextToText,
    PreTrainedTokenizerFast,
    SmolVLMConfig,
    SmolVLMForConditionalGeneration,
)

try:  # transformers >= 5.2x: the PIL backend needs no torchvision (the default backend does)
    from transformers import SmolVLMImageProcessorPil as _ImageProcessor
except ImportError:  # pragma: no cover - older transformers
    from transformers import SmolVLMImageProcessor as _ImageProcessor  # type: ignore[assignment]

from react_cosim.scenario.settings import VlmSettings  # noqa: E402
from react_cosim.vehicle.vlm import chat, decode, fixed_shape, grammar  # noqa: E402

FEED_WIDTH = 8  # most tokens fed per sequence and decode pass (longer forced text takes more passes)

# (vision: hidden, layers, heads, patch; text: hidden, layers, heads, kv heads, mlp; scale factor)
PRESETS = {
    "micro": dict(v_hidden=32, v_layers=1, v_heads=2, patch=16, t_hidden=64, t_layers=2, t_heads=2, t_kv=1, t_mlp=128,
                  scale=2, image_px=64),
    "tiny": dict(v_hidden=96, v_layers=2, v_heads=4, patch=8, t_hidden=192, t_layers=4, t_heads=6, t_kv=2, t_mlp=512,
                 scale=2, image_px=64),
}
# SmolVLM2-500M's shapes (SigLIP-B/16 at 512 px, SmolLM2-360M), for random-weight latency checks
SMOLVLM2_500M = dict(v_hidden=768, v_layers=12, v_heads=12, v_mlp=3072, patch=16, t_hidden=960, t_layers=32, t_heads=15,
                     t_kv=5, t_mlp=2560, scale=4, image_px=512, vocab=49280)


# ---------------------------------------------------------------- tokenizer

# pre-tokenizer pieces: special tokens; a word with its leading space; a one-decimal number of at
# most two integer digits as ONE token (an answer number costs one decoding step); other signed
# integers and decimal parts; whitespace and single characters
_SPLIT = r"<[^<>\s]+>| ?[A-Za-z]+|-?\d{1,2}\.\d|-?\d+|\.\d+|\s|[^\sA-Za-z\d]"


def answer_numbers(max_int: int = 59) -> list[str]:
    """Every one-decimal number the answer grammar allows (|value| <= max_int.9), signed zero included."""
    mags = [f"{i}.{d}" for i in range(max_int + 1) for d in range(10)]
    return mags + ["-" + m for m in mags]


def train_tokenizer(texts: list[str], min_frequency: int = 1) -> PreTrainedTokenizerFast:
    """A word-level tokenizer over the prompt corpus (the ``tokenizers`` library). Every answer
    number (-59.9..59.9, one decimal) is a single token, words carry their leading space, and every
    integer -99..99, decimal .0-.9 and printable character is in the vocabulary, so any text the
    answer grammar allows is encodable and decoding is exact. Fewer, larger tokens mean fewer
    decoding steps per answer (median 15 after the prompt pass for the shipped model, was 30)."""
    from tokenizers import Regex, Tokenizer, decoders, models, pre_tokenizers, trainers  # noqa: PLC0415

    tok = Tokenizer(models.WordLevel(unk_token="<unk>"))
    tok.pre_tokenizer = pre_tokenizers.Split(Regex(_SPLIT), behavior="isolated")
    tok.decoder = decoders.Fuse()
    base = [str(i) for i in range(-99, 100)] + [f".{d}" for d in range(10)] + answer_numbers() \
        + list("dW: (),.-\n") + [chr(c) for c in range(33, 127)]
    trainer = trainers.WordLevelTrainer(special_tokens=list(chat.SPECIAL_TOKENS), min_frequency=min_frequency)
    # each base piece on its own line, so the pre-tokenizer keeps it whole (no leading space)
    tok.train_from_iterator(list(texts) + ["\n".join(base)] * max(1, min_frequency), trainer=trainer)
    fast = PreTrainedTokenizerFast(tokenizer_object=tok, bos_token=chat.BOS, eos_token=chat.EOU, pad_token="<pad>",
                                   unk_token="<unk>",
                                   extra_special_tokens={"image_token": chat.IMAGE, "fake_image_token": chat.FAKE,
                                                         "global_image_token": chat.GLOBAL_IMG})
    fast.add_special_tokens({"additional_special_tokens": [chat.IMAGE, chat.FAKE, chat.GLOBAL_IMG]})
    return fast


# ---------------------------------------------------------------- config and processor

def make_config(preset: str, tokenizer, image_px: int | None = None) -> SmolVLMConfig:
    """The SmolVLM config of a size preset (``tiny`` or ``micro``) for ``tokenizer``, at the preset's image size (px) unless given."""
    if preset not in PRESETS:
        raise ValueError(f"unknown preset '{preset}'; available: {', '.join(PRESETS)}")
    p = dict(PRESETS[preset])
    return _config(p, len(tokenizer), tokenizer, image_px or p["image_px"])


def smolvlm2_500m_config(tokenizer=None) -> SmolVLMConfig:
    """SmolVLM2-500M's architecture (random weights), for latency checks without the checkpoint."""
    p = dict(SMOLVLM2_500M)
    return _config(p, p["vocab"] if tokenizer is None else max(p["vocab"], len(tokenizer)), tokenizer, p["image_px"])


def _config(p: dict, vocab: int, tokenizer, image_px: int) -> SmolVLMConfig:
    ids = _special_ids(tokenizer) if tokenizer is not None else {"pad": 2, "bos": 1, "eos": 0, "image": 3}
    return SmolVLMConfig(  # type: ignore[call-arg]  # token ids go to the text config through **kwargs
        vision_config=dict(hidden_size=p["v_hidden"], intermediate_size=p.get("v_mlp", 2 * p["v_hidden"]),
                           num_hidden_layers=p["v_layers"], num_attention_heads=p["v_heads"], image_size=image_px,
                           patch_size=p["patch"]),
        text_config=dict(model_type="llama", vocab_size=vocab, hidden_size=p["t_hidden"], intermediate_size=p["t_mlp"],
                         num_hidden_layers=p["t_layers"], num_attention_heads=p["t_heads"],
                         num_key_value_heads=p["t_kv"], max_position_embeddings=2048, rope_theta=10000.0,
                         pad_token_id=ids["pad"], bos_token_id=ids["bos"], eos_token_id=ids["eos"],
                         tie_word_embeddings=False),
        scale_factor=p["scale"], image_token_id=ids["image"], pad_token_id=ids["pad"],
        bos_token_id=ids["bos"], eos_token_id=ids["eos"])


def _special_ids(tokenizer) -> dict:
    return {"pad": tokenizer.pad_token_id, "bos": tokenizer.convert_tokens_to_ids(chat.BOS),
            "eos": tokenizer.eos_token_id, "image": tokenizer.convert_tokens_to_ids(chat.IMAGE)}


def image_processor(image_px: int):
    """SmolVLM's image processor (its PIL backend: no torchvision) with splitting off: one image
    of ``image_px`` per BEV frame."""
    return _ImageProcessor(do_image_splitting=False, do_resize=True, size={"longest_edge": image_px},
                                 max_image_size={"longest_edge": image_px}, do_pad=True)


# ---------------------------------------------------------------- loading

from react_cosim.vehicle.vlm.paths import ModelError, resolve_model_dir, shipped_model_dir  # noqa: E402,F401 - re-exported


class VlmRunner:
    """A model + tokenizer + image processor and the answer grammar, ready to query."""

    def __init__(self, model, tokenizer, opts: VlmSettings, m_residuals: int = 6, model_dir: Path | None = None,
                 shared: "VlmRunner | None" = None):
        """``shared``: a runner of the same model whose decoder weights (the fused copies) this one reuses."""
        self.dir = model_dir
        self.opts = opts
        self.tokenizer = tokenizer
        self.model = model
        cfg = model.config
        self.image_px = int(cfg.vision_config.image_size)
        self.seq_len = chat.image_seq_len(self.image_px, int(cfg.vision_config.patch_size), int(cfg.scale_factor))
        self.processor = image_processor(self.image_px)
        self.table = token_table(self.tokenizer, m_residuals)
        self._reason_mask = torch.full((len(self.table.token_strings),), float("-inf"), device=opts.device)
        self._reason_mask[self.table.reason_ids + self.table.newline_ids] = 0.0
        self._allowed: dict = {}
        self.pad_id = int(tokenizer.pad_token_id)
        self.image_id = int(tokenizer.convert_tokens_to_ids(chat.IMAGE))
        self.decoder: fixed_shape.FixedShapeDecoder = (shared.decoder.with_limits(opts.max_new_tokens) if shared is not None
                        else fixed_shape.FixedShapeDecoder(model, opts.max_new_tokens, FEED_WIDTH))

    @classmethod
    def load(cls, model_dir: Path, opts: VlmSettings, m_residuals: int = 6) -> "VlmRunner":
        """A runner for the model in ``model_dir`` with the options' dtype, attention and device (ModelError if unusable)."""
        model_dir = Path(model_dir)
        torch.set_num_threads(max(1, opts.threads))
        from transformers.utils import logging as hf_logging  # noqa: PLC0415
        hf_logging.disable_progress_bar()
        try:
            tokenizer = PreTrainedTokenizerFast.from_pretrained(str(model_dir))
            dtype = torch.bfloat16 if opts.dtype == "bf16" else torch.float32
            model = AutoModelForImageTextToText.from_pretrained(str(model_dir), dtype=dtype, attn_implementation=opts.attn)
        except (OSError, ValueError, KeyError) as exc:
            raise ModelError(f"{model_dir}: cannot load a SmolVLM-architecture model: {exc}") from None
        if getattr(model.config, "model_type", "") not in ("smolvlm", "idefics3"):
            raise ModelError(f"{model_dir}: model_type '{model.config.model_type}' is not SmolVLM")
        model.eval().to(opts.device)
        if opts.dtype == "int8":
            model = torch.ao.quantization.quantize_dynamic(model, {torch.nn.Linear}, dtype=torch.qint8)
        return cls(model, tokenizer, opts, m_residuals, model_dir)

    def image_features(self, bev_pairs: list) -> torch.Tensor:
        """The connector's image tokens (B * 2, seq_len, D) of B BEV pairs (each (2, H, W, 3) uint8)."""
        px = pixel_inputs(self.processor, bev_pairs, self.model.dtype, self.opts.device)
        out = self.model.model.get_image_features(px["pixel_values"], px["pixel_attention_mask"], return_dict=True)
        feats = out.pooler_output
        return torch.cat(feats, dim=0) if isinstance(feats, (list, tuple)) else feats

    def generate_many(self, queries: list, digests: bool = False) -> list:
        """Answers (``decode.Answer``) to [(prompt text, BEV pair)], each the same as asked alone
        (``digests``: with a hash of the logits each answer was decided on)."""
        return decode.generate_batch(self, queries, digests)

    def encode_prompt(self, prompt: str) -> torch.Tensor:
        """Token ids (1, T) of the chat text up to ``Assistant:``, image tokens included."""
        return torch.tensor([decode.prompt_ids(self, prompt)], device=self.opts.device)

    def generate(self, prompt: str, bev_pair: np.ndarray) -> tuple[str, int, float]:
        """Greedy decoding under the answer grammar at fixed shapes: (text, generated tokens, wall ms)."""
        answer = decode.generate_batch(self, [(prompt, bev_pair)])[0]
        return answer.text, answer.n_tokens, answer.wall_ms

    def residuals(self, prompt_text: str, bev_pair: np.ndarray, m: int) -> tuple[list | None, str, int, float]:
        """Generate and strictly parse: (M residual pairs or None when unusable, text, generated
        tokens, wall ms)."""
        text, n_tokens, ms = self.generate(prompt_text, bev_pair)
        return chat.answer_residuals(text, m), text, n_tokens, ms

    def _allowed_tensor(self, state) -> torch.Tensor:
        t = self._allowed.get(state)
        if t is None:
            t = torch.tensor(self.table.allowed(state), dtype=torch.long, device=self.opts.device)
            self._allowed[state] = t
        return t


def pixel_inputs(processor, pairs: list, dtype, device: str = "cpu") -> dict:
    """B BEV pairs (each (2, H, W, 3) uint8) -> ``pixel_values`` (B, 2, 3, S, S) and its mask."""
    out = processor(images=[[p[0], p[1]] for p in pairs], return_tensors="pt")
    return {"pixel_values": out["pixel_values"].to(device, dtype),
            "pixel_attention_mask": out["pixel_attention_mask"].to(device)}


def token_table(tokenizer, m_residuals: int) -> grammar.TokenTable:
    """Decoded text of every token id ('' for special tokens) and the grammar masks over it."""
    special = set(tokenizer.all_special_ids)
    strings = []
    for i in range(len(tokenizer)):
        strings.append("" if i in special else tokenizer.decode([i], clean_up_tokenization_spaces=False))
    return grammar.TokenTable(strings, int(tokenizer.eos_token_id), grammar.AnswerGrammar(m=m_residuals))


def device_problem(device: str) -> str | None:
    """Why ``device`` cannot run the model here (None when it can): a CUDA device needs a CUDA build
    of torch that sees a GPU."""
    if device.startswith("cuda") and not torch.cuda.is_available():
        return f"--device {device}: this torch build sees no CUDA GPU (torch {torch.__version__})"
    return None


def device_name(device: str) -> str:
    """The device in words, for provenance: ``cpu (AVX512)`` or ``cuda:0 (NVIDIA H100 ...)``."""
    if device.startswith("cuda"):
        return f"{device} ({torch.cuda.get_device_name(torch.device(device))})"
    return f"cpu ({torch.backends.cpu.get_cpu_capability()})"


def intra_op_threads() -> int:
    """torch's intra-op thread count in this process."""
    return torch.get_num_threads()


_RUNNERS: dict = {}


def get_runner(opts: VlmSettings, m_residuals: int = 6) -> VlmRunner:
    """One loaded model per process and option set (episodes reuse it)."""
    path = resolve_model_dir(opts.model)
    key = (str(path.resolve()), opts, m_residuals)
    if key not in _RUNNERS:
        _RUNNERS[key] = VlmRunner.load(path, opts, m_residuals)
    return _RUNNERS[key]


def new_model(config: SmolVLMConfig, seed: int) -> SmolVLMForConditionalGeneration:
    """A SmolVLM model with random weights drawn from ``seed``."""
    torch.manual_seed(seed)
    return SmolVLMForConditionalGeneration(config)
