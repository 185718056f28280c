"""Chat text for a SmolVLM-architecture model, with image tokens expanded as the SmolVLM
processor does for an unsplit image, and the training target (chain-of-thought + answer). Pure.

Template (SmolVLM2's)::

    <|im_start|>User:{IMG now}{IMG past}{prompt}<end_of_utterance>\\nAssistant:{reasoning}\\n{answer}<end_of_utterance>

with ``IMG = <fake_token_around_image><global-img>`` + ``<image>`` x image_seq_len +
``<fake_token_around_image>``; ``image_seq_len = (image_size / patch_size)^2 / scale_factor^2``.
"""
from __future__ import annotations

from react_cosim.vehicle.react import prompt

BOS = "<|im_start|>"
EOU = "<end_of_utterance>"
IMAGE = "<image>"
FAKE = "<fake_token_around_image>"
GLOBAL_IMG = "<global-img>"
SPECIAL_TOKENS = (BOS, EOU, IMAGE, FAKE, GLOBAL_IMG, "<pad>", "<unk>")
N_IMAGES = 2  # the BEV pair: now, then dt ago


def image_seq_len(image_size_px: int, patch_size_px: int, scale_factor: int) -> int:
    """Image tokens per image: the patch count (image size over patch size, squared) over ``scale_factor``^2."""
    return int((image_size_px // patch_size_px) ** 2 // (scale_factor ** 2))


def image_block(seq_len: int) -> str:
    """One image's text: the wrapper and global-image tokens, ``seq_len`` image tokens, the wrapper token again."""
    return FAKE + GLOBAL_IMG + IMAGE * seq_len + FAKE


def user_text(prompt: str, seq_len: int, n_images: int = N_IMAGES) -> str:
    """Everything up to and including ``Assistant:`` (what the model is conditioned on)."""
    return f"{BOS}User:" + image_block(seq_len) * n_images + prompt + f"{EOU}\nAssistant:"


def answer_text(residuals: list) -> str:
    """The answer line, one decimal (what training targets contain)."""
    return prompt.format_residuals(residuals, 1)


def target_text(reasoning: str, residuals: list) -> str:
    """Chain-of-thought line, newline, answer (the end-of-utterance token is appended by the tokenizer step)."""
    if "\n" in reasoning:
        raise ValueError("the reasoning must be one line")
    return f"{reasoning}\n{answer_text(residuals)}"


def answer_residuals(text: str, m: int) -> list | None:
    """The M residual pairs of a generated answer (end-of-utterance tokens ignored), strictly
    parsed; None when the text is not a usable answer."""
    try:
        return prompt.parse_residuals(text.replace(EOU, ""), m)
    except prompt.ResidualFormatError:
        return None
