"""``react-cosim planner-server``: the VLM planner service alone (``react_cosim.vehicle.vlm.service``), and the
``--planner-server`` options that ``run`` and ``study`` share. torch is imported only by the server."""
from __future__ import annotations

import argparse
import os
import sys
import threading
import time
from pathlib import Path

from react_cosim.scenario.settings import VLM_ATTN, VLM_DTYPES

EXIT_USAGE = 2
DEFAULT_LISTEN = "tcp/127.0.0.1:7450"
DEFAULT_SERVICE_FILE = "react_cosim_secrets/planner.service"
DEFAULT_WORKERS = max(1, min(2, os.cpu_count() or 1))


def add_parser(sub) -> None:
    """Add ``planner-server`` to ``sub``."""
    p = sub.add_parser(
        "planner-server", help="serve the VLM planner to many egos and episodes (batched)",
        description="Load a VLM once and answer the REACT queries of every ego that connects over Zenoh, in "
                    "dynamic batches. Answers are the same as with the ego's own model, whatever the batch. "
                    "Clients find the endpoint, id and secret in --service-file (mode 0600): give it to "
                    "'react-cosim run|study --planner-server ENDPOINT --planner-service-file FILE'.")
    p.add_argument("--model", default="", metavar="DIR", help="model directory (default: the shipped react-tiny)")
    p.add_argument("--device", default="cpu", help="cpu (default) or cuda[:N] (a GPU, where there is one)")
    p.add_argument("--dtype", default="fp32", choices=[d for d in VLM_DTYPES if d != "int8"],
                   help="weights dtype (default fp32; int8 is refused: its activation scales depend on the batch)")
    p.add_argument("--attn", default="sdpa", choices=VLM_ATTN, help="the vision encoder's attention (default sdpa)")
    p.add_argument("--max-batch", type=int, default=16, help="most queries answered in one batch (default 16)")
    p.add_argument("--max-wait-ms", type=float, default=5.0,
                   help="how long the first query of a batch waits for others (default 5 ms; never changes an answer)")
    p.add_argument("--threads", type=int, default=1, help="torch intra-op threads, fixed (default 1)")
    p.add_argument("--workers", type=int, default=DEFAULT_WORKERS,
                   help=f"batches decoded at once, each on its own thread (default {DEFAULT_WORKERS}: the cores, at "
                        "most 2); answers are the same with any number")
    p.add_argument("--max-new-tokens", type=int, default=96, help="default generation budget (queries may ask for another)")
    p.add_argument("--listen", default=DEFAULT_LISTEN, help=f"endpoint to listen on (default {DEFAULT_LISTEN})")
    p.add_argument("--allow-remote", action="store_true", help="allow a non-loopback --listen endpoint")
    p.add_argument("--service-file", default=DEFAULT_SERVICE_FILE, metavar="FILE",
                   help=f"the service's endpoint, id and secret (mode 0600): reused if it exists, else written "
                        f"(default ./{DEFAULT_SERVICE_FILE})")
    p.add_argument("--stats-file", default=None, metavar="FILE", help="write the served/dropped/batch counts here at exit")
    p.add_argument("--parent-pid", type=int, default=None, help=argparse.SUPPRESS)


def add_client_args(p: argparse.ArgumentParser) -> None:
    """The ``--planner-server`` options of ``run`` and ``study``."""
    g = p.add_argument_group("VLM planner service (with the vlm planner)")
    g.add_argument("--planner-server", default=None, metavar="ENDPOINT",
                   help="use a running 'react-cosim planner-server' at ENDPOINT instead of starting one")
    g.add_argument("--planner-service-file", default=DEFAULT_SERVICE_FILE, metavar="FILE",
                   help=f"that server's --service-file (default ./{DEFAULT_SERVICE_FILE})")
    g.add_argument("--no-planner-server", action="store_true",
                   help="each ego runs its own model (no service); results are the same")
    g.add_argument("--planner-max-batch", type=int, default=16, help="max batch of a started service (default 16)")


def service_choice(args: argparse.Namespace):
    """What ``run``/``study`` should do about the service: ``None`` (own model), ``"start"``, or the
    ``ServiceInfo`` of a running one; ValueError naming the option when it cannot be used."""
    if args.no_planner_server:
        if args.planner_server:
            raise ValueError("--planner-server and --no-planner-server exclude each other")
        return None
    if args.planner_max_batch < 1:
        raise ValueError(f"--planner-max-batch {args.planner_max_batch}: expected at least 1")
    if not args.planner_server:
        return "start"
    from react_cosim.vehicle.vlm import client  # noqa: PLC0415
    from react_cosim.wire import endpoints  # noqa: PLC0415

    endpoints.check(args.planner_server, getattr(args, "allow_remote", False))
    info = client.read_service_file(Path(args.planner_service_file))
    return client.ServiceInfo(args.planner_server, info.service_id, info.secret_hex)


def cmd_planner_server(args: argparse.Namespace) -> int:
    """``planner-server``: load, warm up, print one ``ready ...`` line, serve until Ctrl-C / SIGTERM."""
    from react_cosim.scenario.fields import SettingsError  # noqa: PLC0415
    from react_cosim.scenario.settings import VlmSettings  # noqa: PLC0415
    from react_cosim.vehicle.vlm import client  # noqa: PLC0415
    from react_cosim.vehicle.vlm.paths import ModelError, resolve_model_dir  # noqa: PLC0415
    from react_cosim.wire import endpoints  # noqa: PLC0415

    try:
        if min(args.max_batch, args.threads, args.workers) < 1:
            raise ValueError(f"--max-batch {args.max_batch}, --threads {args.threads} and --workers {args.workers}: "
                             "expected at least 1")
        resolve_model_dir(args.model)
        opts = VlmSettings(model=args.model, dtype=args.dtype, attn=args.attn, device=args.device,
                           threads=args.threads, max_new_tokens=args.max_new_tokens)
        path = Path(args.service_file)
        if path.exists():
            info = client.read_service_file(path)
        else:
            endpoints.check(args.listen, args.allow_remote)
            path.parent.mkdir(parents=True, exist_ok=True)
            info = client.new_service(args.listen)
            client.write_service_file(path, info)
        endpoints.check(info.endpoint, args.allow_remote)
    except (ValueError, ModelError, SettingsError, OSError) as exc:
        print(f"error: planner-server: {exc}", file=sys.stderr)
        return EXIT_USAGE
    from react_cosim.vehicle.vlm import service  # noqa: PLC0415
    from react_cosim.wire.endpoints import SessionError  # noqa: PLC0415

    stop = threading.Event()
    if args.parent_pid:
        threading.Thread(target=_watch_parent, args=(args.parent_pid, stop), daemon=True).start()
    try:
        return service.main(opts, info, args.max_batch, args.max_wait_ms, args.allow_remote,
                            Path(args.stats_file) if args.stats_file else None,
                            announce=lambda line: print(line, flush=True), stop=stop, workers=args.workers)
    except (SessionError, ValueError, ModelError) as exc:
        print(f"error: planner-server: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except RuntimeError as exc:  # torch refusing the device or the model (e.g. out of memory)
        print(f"error: planner-server: {' '.join(str(exc).split())[:400]}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


def _watch_parent(pid: int, stop: threading.Event) -> None:
    while not stop.is_set():
        if os.getppid() != pid:
            stop.set()
        time.sleep(0.5)
