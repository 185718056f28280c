"""The learning commands of ``react-cosim``: ``dataset``, ``train`` and ``eval-model``, plus the
``--vlm-*`` options of ``run``. torch and transformers are imported only when a command needs them."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from react_cosim.scenario.settings import PROMPT_VARIANTS, VLM_ATTN, VLM_DTYPES

EXIT_USAGE = 2


def _fail(msg: str) -> int:
    print(f"error: {msg}", file=sys.stderr)
    return EXIT_USAGE


def add_vlm_run_args(p: argparse.ArgumentParser) -> None:
    """Add the ``--vlm-*`` options of ``run`` and ``sim`` to ``p``."""
    g = p.add_argument_group("VLM planner (--planner vlm)")
    g.add_argument("--vlm-model", default=None, metavar="DIR",
                   help="SmolVLM-architecture model directory (default: the shipped react-tiny); never downloaded")
    g.add_argument("--vlm-dtype", default=None, choices=VLM_DTYPES, help="weights dtype (default fp32)")
    g.add_argument("--vlm-attn", default=None, choices=VLM_ATTN, help="attention implementation (default sdpa)")
    g.add_argument("--vlm-prompt", default=None, choices=PROMPT_VARIANTS, help="prompt variant (default compact)")
    g.add_argument("--vlm-max-new-tokens", type=int, default=None, help="generation budget (default 96)")


def vlm_overrides(args: argparse.Namespace) -> dict:
    """The ``--vlm-*`` options that were given, as VLM settings overrides (unset ones left out)."""
    out = {"model": args.vlm_model, "dtype": args.vlm_dtype, "attn": args.vlm_attn, "prompt": args.vlm_prompt,
           "max_new_tokens": args.vlm_max_new_tokens}
    return {k: v for k, v in out.items() if v is not None}


def check_vlm(model: str) -> str | None:
    """Fail fast (before any episode) when the model directory cannot be used ('' = the shipped model)."""
    from react_cosim.vehicle.vlm.paths import ModelError, resolve_model_dir  # noqa: PLC0415

    try:
        resolve_model_dir(model)
    except ModelError as exc:
        return str(exc)
    return None


def add_parsers(sub) -> None:
    """Add the ``dataset``, ``train`` and ``eval-model`` sub-commands to ``sub``."""
    p = sub.add_parser("dataset", help="record a chain-of-thought training set from the closed loop",
                       description="Run scenarios on seeds with a reference planner and record every few REACT "
                                   "queries: prompt, BEV pair, reasoning line and residual answer (docs/dataset.md).")
    p.add_argument("--scenarios", nargs="+", required=True, help="scenario YAML files")
    p.add_argument("--seeds", required=True, help="half-open seed range A:B; a training set needs seeds 100000 and above (train refuses "
                        "lower ones: they are evaluation seeds)")
    p.add_argument("--out", required=True, help="new or empty output folder")
    p.add_argument("--every-steps", type=int, default=3, help="record every N-th REACT query (default 3)")
    p.add_argument("--val-every", type=int, default=5, help="seeds with seed %% N == 0 go to val.jsonl (default 5)")
    p.add_argument("--planner", default="rule", choices=["rule", "alert_brake", "vlm"],
                   help="planner that drives the egos (default rule)")
    p.add_argument("--label", default=None, choices=["rule", "alert_brake"],
                   help="reference planner whose answers are recorded (default: --planner; rule when --planner is vlm). "
                        "'--planner vlm --label rule' records the states a model visits with the rule's answers")
    p.add_argument("--vlm-model", default=None, metavar="DIR", help="with --planner vlm: the driving model directory")
    p.add_argument("--quiet", action="store_true")
    p = sub.add_parser("train", help="train a SmolVLM-architecture planner model (CoT SFT)",
                       description="Train a model from a data set built by 'react-cosim dataset'.")
    p.add_argument("--data", required=True, nargs="+", metavar="DIR",
                   help="data set folder(s); several are pooled (e.g. a rule-driven and a model-driven set)")
    p.add_argument("--out", required=True, help="model output folder (a checkpoint/ subfolder is kept for --resume)")
    p.add_argument("--preset", default="tiny", choices=["tiny", "micro"],
                   help="model size preset: tiny (the shipped react-tiny) or micro (tests)")
    p.add_argument("--base", default="", metavar="DIR", help="fine-tune this model directory instead")
    p.add_argument("--lora", action="store_true", help="with --base: LoRA adapters (needs peft)")
    p.add_argument("--steps", type=int, default=3000, help="optimizer steps (default 3000)")
    p.add_argument("--batch-size", type=int, default=16, help="samples per step (default 16)")
    p.add_argument("--lr", type=float, default=2e-3, help="peak AdamW learning rate (default 2e-3)")
    p.add_argument("--eval-every", type=int, default=500, help="validation (loss, minADE) every N steps")
    p.add_argument("--eval-samples", type=int, default=64, help="validation samples decoded for minADE (default 64)")
    p.add_argument("--save-every", type=int, default=500, help="checkpoint every N steps")
    p.add_argument("--max-minutes", type=float, default=0.0, help="stop and save after this much wall time")
    p.add_argument("--seed", type=int, default=0, help="seeds initialisation and data order (default 0)")
    p.add_argument("--hard-weight", type=float, default=1.0,
                   help="draw hard-stop samples (last reference dx <= -10 m) this many times as often (default 1)")
    p.add_argument("--threads", type=int, default=2, help="torch CPU threads (default 2)")
    p.add_argument("--prompt", default="compact", choices=PROMPT_VARIANTS, help="prompt variant (default compact)")
    p.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint (same options)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p = sub.add_parser("eval-model", help="offline metrics of a model on a data set split",
                       description="minADE@1s/2s, minFDE, mIOU, VPQ, format failure rate and latency p50/p95.")
    p.add_argument("--data", required=True, help="data set folder")
    p.add_argument("--model", default="", help="model directory (default: the shipped react-tiny)")
    p.add_argument("--split", default="val", choices=["train", "val"])
    p.add_argument("--ablate", default="none", choices=["none", "bev", "hazard", "nav", "ego"],
                   help="blank one input to see what the model reads")
    p.add_argument("--limit", type=int, default=0, help="evaluate the first N samples only")
    p.add_argument("--dtype", default="fp32", choices=VLM_DTYPES)
    p.add_argument("--attn", default="sdpa", choices=VLM_ATTN)
    p.add_argument("--json", default=None, metavar="FILE", help="also write the figures to FILE")


def cmd_dataset(args: argparse.Namespace, load) -> int:
    """``dataset``: check the options, then record a training set from the closed loop into ``--out``."""
    from react_cosim.learn import dataset  # noqa: PLC0415
    from react_cosim.world.seeds import TRAINING_SEED_MIN, parse_seed_range  # noqa: PLC0415

    try:
        seeds = parse_seed_range(args.seeds)
    except ValueError as exc:
        return _fail(f"--seeds: {exc}")
    if seeds.start < TRAINING_SEED_MIN and not args.quiet:
        print(f"note: seeds below {TRAINING_SEED_MIN} are evaluation seeds; this set can be evaluated on "
              f"(eval-model, fixtures) but react-cosim train refuses it", file=sys.stderr)
    if args.every_steps < 1 or args.val_every < 0:
        return _fail("--every-steps must be >= 1 and --val-every >= 0")
    out = Path(args.out)
    if out.exists() and any(out.iterdir()):
        return _fail(f"--out {out}: folder exists and is not empty (refusing to mix data sets)")
    scenarios = []
    for path in args.scenarios:
        sc, err = load(path)
        if err:
            print(err, file=sys.stderr)
            return EXIT_USAGE
        scenarios.append(sc)
    label = args.label or ("rule" if args.planner == "vlm" else args.planner)
    vlm = {"model": args.vlm_model} if args.vlm_model else {}
    if args.planner == "vlm":
        err = check_vlm(vlm.get("model", ""))
        if err:
            return _fail(err)
    elif args.vlm_model:
        return _fail("--vlm-model needs --planner vlm")
    man = dataset.build(scenarios, seeds, out, every_steps=args.every_steps, val_every=args.val_every,
                        planner=args.planner, label=label, vlm=vlm or None, quiet=args.quiet)
    print(f"{man['samples']['train']} training and {man['samples']['val']} validation samples in {out} "
          f"(validation seeds {man['val_seeds']})")
    return 0


def cmd_train(args: argparse.Namespace) -> int:
    """``train``: train a model on the data set folders and print the result as JSON."""
    try:
        from react_cosim.learn import train as tr  # noqa: PLC0415
        cfg = tr.TrainConfig(preset=args.preset, prompt=args.prompt, steps=args.steps, batch_size=args.batch_size,
                             lr=args.lr, eval_every=args.eval_every, eval_samples=args.eval_samples, save_every=args.save_every,
                             seed=args.seed,
                             threads=args.threads, max_minutes=args.max_minutes, base=args.base, lora=args.lora,
                             hard_weight=args.hard_weight)
        res = tr.train([Path(d) for d in args.data], Path(args.out), cfg, resume=args.resume, quiet=args.quiet)
    except (FileNotFoundError, ValueError, RuntimeError) as exc:
        return _fail(str(exc))
    print(json.dumps(res, indent=2))
    return 0


def cmd_eval(args: argparse.Namespace) -> int:
    """``eval-model``: print a model's offline metrics on a data set split (and write them to ``--json``)."""
    try:
        from react_cosim.learn import evaluate as ev  # noqa: PLC0415
        from react_cosim.scenario.settings import VlmSettings
        res = ev.evaluate(Path(args.data), args.model, args.split, args.ablate, args.limit,
                          VlmSettings(model=args.model, dtype=args.dtype, attn=args.attn))
    except (FileNotFoundError, ValueError, RuntimeError) as exc:
        return _fail(str(exc))
    width = max(len(k) for k in res)
    for k, v in res.items():
        print(f"{k:<{width}}  {v}")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
    return 0
