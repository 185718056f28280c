"""``react-cosim train``: chain-of-thought SFT of a SmolVLM-architecture model on a data set from
``react-cosim dataset``. Causal cross-entropy on the reasoning and answer tokens only (the prompt
and image tokens are masked with -100), AdamW with warm-up and cosine decay, seeded.

``out`` receives the model folder (``config.json``, ``model.safetensors``, tokenizer files,
``preprocessor_config.json``), ``train_config.json``, ``train_log.jsonl`` (loss, validation loss and
minADE per evaluation), ``training_data.json`` (the scenarios, networks and seeds of every data
set, for the model card) and ``checkpoint/`` (model + optimizer + step, rewritten every
``save_every`` steps; ``--resume`` continues from it with the same data order).

A data set holding any seed below 100000 (an evaluation seed) is refused before anything is
written.
"""
from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from react_cosim.learn import dataset, lineage
from react_cosim.scenario.settings import VlmSettings
from react_cosim.vehicle.vlm import chat
from react_cosim.vehicle.vlm import model as vm
from react_cosim.world import seeds


@dataclass(frozen=True)
class TrainConfig:
    """Options of one training run: model preset, prompt variant, AdamW schedule (steps, samples per step, peak
    learning rate, warm-up steps), validation and checkpoint intervals (steps), seed, CPU threads and wall-time limit (min)."""

    preset: str = "tiny"
    prompt: str = "compact"
    steps: int = 3000
    batch_size: int = 16
    lr: float = 2e-3
    weight_decay: float = 0.01
    warmup_steps: int = 100
    eval_every: int = 500
    eval_samples: int = 64
    save_every: int = 500
    seed: int = 0
    threads: int = 2
    max_minutes: float = 0.0  # stop early (and save) after this much wall time; 0 = no limit
    hard_weight: float = 1.0  # sampling weight of hard-stop samples (HARD_STOP_DX_M) relative to the others
    base: str = ""            # fine-tune this model directory instead of training from scratch
    lora: bool = False


HARD_STOP_DX_M = -10.0  # a sample is a hard stop when its last reference residual dx is at or below this


def sampling_weights(samples: list[dict], hard_weight: float) -> np.ndarray | None:
    """Per-sample draw probabilities (N,), or None for uniform epochs: hard-stop samples (the last
    reference residual at least 10 m behind the nominal plan) weigh ``hard_weight``, others 1."""
    if hard_weight == 1.0:
        return None
    if hard_weight <= 0:
        raise ValueError(f"hard_weight must be > 0, got {hard_weight}")
    w = np.array([hard_weight if r["residuals"][-1][0] <= HARD_STOP_DX_M else 1.0 for r in samples])
    return w / w.sum()


def load_split(data_dirs: list[Path], split: str) -> list[dict]:
    """The samples of one split of several data sets, their BEV paths made absolute."""
    out = []
    for d in data_dirs:
        for rec in dataset.load_samples(d, split):
            rec["bev"] = [str((Path(d) / n).resolve()) for n in rec["bev"]]
            out.append(rec)
    return out


def load_pairs(data_dir: Path, samples: list[dict]) -> np.ndarray:
    """(N, 2, S, S, 3) uint8 BEV pairs of the samples (their ``bev`` names relative to
    ``data_dir``, or absolute as ``load_split`` makes them)."""
    import cv2  # noqa: PLC0415

    out = []
    for rec in samples:
        imgs = []
        for name in rec["bev"]:
            img = cv2.imread(str(Path(data_dir) / name), cv2.IMREAD_COLOR)
            if img is None:
                raise FileNotFoundError(f"{Path(data_dir) / name}: missing or unreadable BEV image")
            imgs.append(img[:, :, ::-1])
        out.append(np.stack(imgs))
    return np.stack(out) if out else np.zeros((0, 2, 64, 64, 3), np.uint8)


class Encoded:
    """Token ids of each sample's conditioning text and its target (target ends with EOS)."""

    def __init__(self, tokenizer, samples: list[dict], variant: str, seq_len: int):
        key = "prompt_compact" if variant == "compact" else "prompt_full"
        eos = tokenizer.eos_token_id
        self.prompt_ids = [tokenizer(chat.user_text(r[key], seq_len), add_special_tokens=False)["input_ids"] for r in samples]
        self.target_ids = [tokenizer(r["target"], add_special_tokens=False)["input_ids"] + [eos] for r in samples]
        self.pad = tokenizer.pad_token_id

    def batch(self, idx: list[int]) -> dict:
        """Padded ``input_ids``, ``labels`` (-100 outside the target) and ``attention_mask``, each (B, T), of samples ``idx``."""
        seqs = [self.prompt_ids[i] + self.target_ids[i] for i in idx]
        n = max(len(s) for s in seqs)
        ids = torch.full((len(idx), n), self.pad, dtype=torch.long)
        labels = torch.full((len(idx), n), -100, dtype=torch.long)
        att = torch.zeros((len(idx), n), dtype=torch.long)
        for k, i in enumerate(idx):
            p, t = self.prompt_ids[i], self.target_ids[i]
            ids[k, :len(p) + len(t)] = torch.tensor(p + t)
            labels[k, len(p):len(p) + len(t)] = torch.tensor(t)
            att[k, :len(p) + len(t)] = 1
        return {"input_ids": ids, "labels": labels, "attention_mask": att}


def ade_fde(pred: list, ref: list) -> tuple[float, float, float]:
    """ADE over the first 1 s and 2 s of residual points and FDE at the last point (m). Residuals
    share the nominal plan, so position errors equal residual errors."""
    from react_cosim.report import metrics  # noqa: PLC0415

    return metrics.ade(pred, ref, 2), metrics.ade(pred, ref, 4), metrics.fde(pred, ref)


def evaluate_generation(runner: vm.VlmRunner, samples: list[dict], pairs: np.ndarray, variant: str) -> dict:
    """Generate for each sample; minADE@1s/2s, minFDE (m), format failures."""
    key = "prompt_compact" if variant == "compact" else "prompt_full"
    a1, a2, f, fails = [], [], [], 0
    m = len(samples[0]["residuals"]) if samples else 6
    for rec, pair in zip(samples, pairs):
        pred, _, _, _ = runner.residuals(rec[key], pair, m)
        if pred is None:
            fails += 1
            continue
        x1, x2, xf = ade_fde(pred, rec["residuals"])
        a1.append(x1)
        a2.append(x2)
        f.append(xf)
    mean = (lambda v: round(float(np.mean(v)), 4) if v else None)
    return {"minADE_1s_m": mean(a1), "minADE_2s_m": mean(a2), "minFDE_m": mean(f), "format_failures": fails,
            "n": len(samples)}


def train(data_dir, out: Path, cfg: TrainConfig, resume: bool = False, quiet: bool = False) -> dict:
    """Train on one data set folder or a list of them (their train and val splits are pooled)."""
    dirs = [Path(d) for d in data_dir] if isinstance(data_dir, (list, tuple)) else [Path(data_dir)]
    out = Path(out)
    # refuses evaluation seeds (data sets, their driving models, the base) before anything is written
    training_data = _training_data([lineage.training_provenance(d) for d in dirs], cfg)
    if resume and (out / "training_data.json").is_file():
        _check_resumed_data(out, dirs, training_data)
    train_s = load_split(dirs, "train")
    val_s = load_split(dirs, "val")
    if not train_s:
        raise ValueError(f"{', '.join(str(d) for d in dirs)}: train.jsonl has no samples")
    weights = sampling_weights(train_s, cfg.hard_weight)
    seeds.seed_global_streams(cfg.seed)
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(max(1, cfg.threads))
    ckpt = out / "checkpoint"
    if resume and not (ckpt / "state.pt").is_file():
        raise FileNotFoundError(f"{ckpt}: no checkpoint to resume from")
    tokenizer, model = _model_to_train(cfg, ckpt if resume else None, train_s)
    model.train()
    seq_len = chat.image_seq_len(int(model.config.vision_config.image_size), int(model.config.vision_config.patch_size),
                                 int(model.config.scale_factor))
    processor = vm.image_processor(int(model.config.vision_config.image_size))
    enc = Encoded(tokenizer, train_s, cfg.prompt, seq_len)
    if not quiet:
        print(f"loading {len(train_s)} training and {len(val_s)} validation samples from "
              f"{', '.join(str(d) for d in dirs)}", file=sys.stderr)
    pairs = load_pairs(Path("."), train_s)  # load_split made the BEV paths absolute
    # validation picks spread over the whole val split (several data sets: each contributes)
    n_eval = max(0, cfg.eval_samples)
    val_pick = val_s[::max(1, len(val_s) // n_eval)][:n_eval] if val_s and n_eval else []
    opt = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad], lr=cfg.lr, weight_decay=cfg.weight_decay)
    loop = _Loop(cfg, model, tokenizer, processor, opt, enc, pairs, weights, val_pick, load_pairs(Path("."), val_pick),
                 seq_len, out)
    if resume:
        loop.restore(torch.load(ckpt / "state.pt", weights_only=False))
    out.mkdir(parents=True, exist_ok=True)
    (out / "train_config.json").write_text(json.dumps({**asdict(cfg), "data": [str(d) for d in dirs],
                                                       "train_samples": len(train_s), "val_samples": len(val_s)},
                                                      indent=2) + "\n", encoding="utf-8")
    (out / "training_data.json").write_text(json.dumps(training_data, indent=2) + "\n",
                                            encoding="utf-8")
    stopped_early = loop.run(quiet)
    final = model.merge_and_unload() if cfg.lora else model
    final.eval()
    final.save_pretrained(str(out))
    tokenizer.save_pretrained(str(out))
    processor.save_pretrained(str(out))
    result = {"steps": loop.step, "stopped_early": stopped_early,
              "train_wall_s": round(time.perf_counter() - loop.t_start, 1),
              "log": loop.log[-1] if loop.log else None, "parameters": int(sum(p.numel() for p in final.parameters()))}
    (out / "train_result.json").write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    return result


def _check_resumed_data(out: Path, dirs: list[Path], training_data: dict) -> None:
    """ValueError unless a resumed run trains on the data sets (folders and seeds) it began with."""
    before = lineage.read_json(out / "training_data.json")
    if not isinstance(before, dict) or before.get("seeds") != training_data["seeds"] or \
            [d.get("data") for d in before.get("data_sets", []) if isinstance(d, dict)] != [str(d) for d in dirs]:
        raise ValueError(f"{out / 'training_data.json'}: --resume with other data sets than the run began with "
                         f"({', '.join(str(d) for d in dirs)}); expected the same --data")


def _model_to_train(cfg: TrainConfig, ckpt: Path | None, train_s: list[dict]):
    """The tokenizer and model to train: the checkpoint's (``ckpt``: resuming), the base model's
    (``cfg.base``: fine-tuning) or new ones (a tokenizer trained on the samples' texts, a model of
    ``cfg.preset`` seeded with ``cfg.seed``); with ``cfg.lora`` wrapped in LoRA adapters."""
    if ckpt is not None:
        tokenizer = vm.PreTrainedTokenizerFast.from_pretrained(str(ckpt))
        model: Any = vm.AutoModelForImageTextToText.from_pretrained(str(ckpt))
    elif cfg.base:
        base = vm.resolve_model_dir(cfg.base)
        tokenizer = vm.PreTrainedTokenizerFast.from_pretrained(str(base))
        model = vm.AutoModelForImageTextToText.from_pretrained(str(base))
    else:
        key = "prompt_compact" if cfg.prompt == "compact" else "prompt_full"
        seq0 = 16
        corpus = [chat.user_text(r[key], seq0) for r in train_s] + [r["target"] for r in train_s]
        tokenizer = vm.train_tokenizer(corpus)
        model = vm.new_model(vm.make_config(cfg.preset, tokenizer), cfg.seed)
    if cfg.lora:
        try:
            import peft  # noqa: PLC0415
        except ImportError:
            raise RuntimeError("--lora needs the peft package (pip install peft)") from None
        model = peft.get_peft_model(model, peft.LoraConfig(r=8, lora_alpha=16, target_modules=["q_proj", "v_proj"]))
    return tokenizer, model


def lr_at(cfg: TrainConfig, step: int) -> float:
    """The learning rate at ``step`` (0-based): linear warm-up over ``cfg.warmup_steps``, then cosine
    decay from ``cfg.lr`` to 5% of it at ``cfg.steps``."""
    if step < cfg.warmup_steps:
        return cfg.lr * (step + 1) / cfg.warmup_steps
    frac = (step - cfg.warmup_steps) / max(1, cfg.steps - cfg.warmup_steps)
    return cfg.lr * (0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * min(1.0, frac))))


class _Loop:
    """The optimisation loop of one run: its step count, log, sample order (seeded; saved in the
    checkpoint with the position in the current epoch, so ``--resume`` continues the same order)
    and smoothed loss."""

    def __init__(self, cfg: TrainConfig, model, tokenizer, processor, opt, enc: Encoded, pairs: np.ndarray,
                 weights: np.ndarray | None, val_pick: list[dict], val_pairs: np.ndarray, seq_len: int, out: Path):
        self.cfg, self.model, self.tokenizer, self.processor, self.opt = cfg, model, tokenizer, processor, opt
        self.enc, self.pairs, self.weights = enc, pairs, weights
        self.val_pick, self.val_pairs, self.seq_len, self.out = val_pick, val_pairs, seq_len, out
        self.step = 0
        self.log: list[dict] = []
        self.order_rng = seeds.training_order_rng(cfg.seed)
        self.perm, self.pos = self.epoch_order(), 0
        self.loss_avg: float | None = None
        self.t_start = time.perf_counter()

    def epoch_order(self) -> np.ndarray:
        """The sample indices of the next epoch: a permutation, or weighted draws with replacement."""
        n = len(self.pairs)
        if self.weights is None:
            return self.order_rng.permutation(n)
        return self.order_rng.choice(n, size=n, replace=True, p=self.weights)

    def restore(self, state: dict) -> None:
        """Continue from a checkpoint's state (``state.pt``): optimizer, step, log, order and torch's stream."""
        self.opt.load_state_dict(state["optimizer"])
        self.step, self.log, self.perm, self.pos = state["step"], state["log"], np.asarray(state["perm"]), int(state["pos"])
        self.order_rng.bit_generator.state = state["order_rng"]
        torch.set_rng_state(state["torch_rng"])

    def run(self, quiet: bool) -> bool:
        """Train up to ``cfg.steps``, validating every ``eval_every`` and saving every ``save_every``
        steps; True when it stopped early at ``cfg.max_minutes``."""
        from tqdm import tqdm  # noqa: PLC0415 - comes with transformers

        cfg = self.cfg
        self.t_start = time.perf_counter()
        bar = tqdm(total=cfg.steps, initial=self.step, disable=quiet, desc="train", unit="step", file=sys.stderr)
        stopped_early = False
        while self.step < cfg.steps:
            self.train_step()
            bar.update(1)
            bar.set_postfix(loss=f"{self.loss_avg:.3f}")
            over_time = cfg.max_minutes > 0 and (time.perf_counter() - self.t_start) / 60.0 >= cfg.max_minutes
            if self.step % cfg.eval_every == 0 or self.step == cfg.steps or over_time:
                entry = self.evaluate()
                if not quiet:
                    bar.write(f"step {self.step}: " + ", ".join(f"{k} {v}" for k, v in entry.items() if k != "step"))
            if self.step % cfg.save_every == 0 or self.step == cfg.steps or over_time:
                _save_checkpoint(self.out / "checkpoint", self.model, self.tokenizer, self.processor, self.opt,
                                 {"step": self.step, "order_rng": self.order_rng.bit_generator.state,
                                  "perm": self.perm.tolist(), "pos": self.pos, "log": self.log})
            if over_time:
                stopped_early = True
                break
        bar.close()
        return stopped_early

    def train_step(self) -> None:
        """One AdamW step on the next batch of the order (a new epoch's order when this one runs out)."""
        cfg = self.cfg
        if self.pos + cfg.batch_size > len(self.perm):
            self.perm, self.pos = self.epoch_order(), 0
        idx = [int(i) for i in self.perm[self.pos:self.pos + cfg.batch_size]]
        self.pos += cfg.batch_size
        batch = self.enc.batch(idx)
        batch.update(vm.pixel_inputs(self.processor, [self.pairs[i] for i in idx], torch.float32))
        for g in self.opt.param_groups:
            g["lr"] = lr_at(cfg, self.step)
        loss = self.model(**batch).loss
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.model.parameters(), 1.0)
        self.opt.step()
        self.step += 1
        lv = float(loss.detach())
        self.loss_avg = lv if self.loss_avg is None else 0.95 * self.loss_avg + 0.05 * lv

    def evaluate(self) -> dict:
        """The log entry of this step (train loss, learning rate, wall time, and the validation
        figures when there is a validation split), appended to ``train_log.jsonl``."""
        assert self.loss_avg is not None  # evaluated after a step
        entry = {"step": self.step, "train_loss": round(self.loss_avg, 4), "lr": lr_at(self.cfg, self.step - 1),
                 "wall_s": round(time.perf_counter() - self.t_start, 1)}
        if self.val_pick:
            entry.update(_validate(self.model, self.tokenizer, self.val_pick, self.val_pairs, self.cfg, self.seq_len,
                                   self.processor))
            self.model.train()
        self.log.append(entry)
        with open(self.out / "train_log.jsonl", "a", encoding="utf-8") as fh:
            fh.write(json.dumps(entry) + "\n")
        return entry


def _training_data(provenance: list[dict], cfg: TrainConfig) -> dict:
    """The record a model card quotes: every data set's scenarios, networks and seeds, the union of
    them, and the base model's own record when it was fine-tuned from one of ours."""
    rec: dict = {"data_sets": provenance,
           "scenarios": sorted({s for p in provenance for s in p["scenarios"]}),
           "networks": sorted({n for p in provenance for n in p["networks"].values()}),
           "seeds": [p["seeds"] for p in provenance]}
    if cfg.base:
        base_dir = vm.resolve_model_dir(cfg.base)
        base_rec = lineage.model_record(base_dir)
        lineage.check_model(base_rec, str(base_dir / "training_data.json"), "the base model")
        rec["base"] = {"model": cfg.base, "training_data": base_rec}
    return rec


def _validate(model, tokenizer, val_pick, val_pairs, cfg: TrainConfig, seq_len: int, processor) -> dict:
    model.eval()
    enc = Encoded(tokenizer, val_pick, cfg.prompt, seq_len)
    with torch.no_grad():
        losses = []
        for k in range(0, len(val_pick), cfg.batch_size):
            idx = list(range(k, min(k + cfg.batch_size, len(val_pick))))
            b = enc.batch(idx)
            b.update(vm.pixel_inputs(processor, [val_pairs[i] for i in idx], torch.float32))
            losses.append(float(model(**b).loss))
        runner = vm.VlmRunner(model, tokenizer, VlmSettings(prompt=cfg.prompt), len(val_pick[0]["residuals"]))
        gen = evaluate_generation(runner, val_pick, val_pairs, cfg.prompt)
    return {"val_loss": round(float(np.mean(losses)), 4), **{f"val_{k}": v for k, v in gen.items() if k != "n"}}


def _save_checkpoint(ckpt: Path, model, tokenizer, processor, opt, state: dict) -> None:
    tmp = ckpt.with_name(ckpt.name + ".tmp")
    tmp.mkdir(parents=True, exist_ok=True)
    model.save_pretrained(str(tmp))
    tokenizer.save_pretrained(str(tmp))
    processor.save_pretrained(str(tmp))
    torch.save({**state, "optimizer": opt.state_dict(), "torch_rng": torch.get_rng_state()}, tmp / "state.pt")
    if ckpt.exists():
        import shutil  # noqa: PLC0415
        shutil.rmtree(ckpt)
    tmp.rename(ckpt)
