"""The options that leave something to look at per episode (``run --sumo-output/--keep-replay/--trace``)
and ``react-cosim replay``."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from react_cosim.sim.outputs import SUMO_OUTPUTS, VIDEO_FORMATS, OutputOptions, ReplayError, parse_sumo_outputs


def add_output_args(p: argparse.ArgumentParser) -> None:
    """Per-episode outputs under OUT/episodes/<seed>/ (all off by default)."""
    g = p.add_argument_group("per-episode outputs (under OUT/episodes/<seed>/; all off by default)")
    g.add_argument("--sumo-output", default=None, metavar="LIST",
                   help=f"SUMO's own outputs, comma-separated: {', '.join(SUMO_OUTPUTS)} (fcd as SUMO's fcd.xml, "
                        "fcd-csv adds fcd.csv beside it; tripinfo and collisions as CSV; ssm as XML with TTC, PET "
                        "and DRAC of the egos)")
    g.add_argument("--keep-replay", action="store_true",
                   help="keep what 'react-cosim replay' needs: the route file, the egos' commands and a "
                        "replay.sumocfg for sumo-gui")
    g.add_argument("--trace", action="store_true",
                   help="trace.csv.gz: per step and ego, position, speed, gap to the leader, distance to the "
                        "hazard, alert state, REACT activity, residuals applied and the speed commanded; and "
                        "speed.png (speed and gap against time; with --baseline both planners overlaid)")
    g.add_argument("--video", action="store_true",
                   help="<ego>.mp4 (or .gif, see --video-format): the annotated BEV pair of every step with a "
                        "caption strip (time, speed, alert state, REACT active, collision)")
    g.add_argument("--video-format", default=None, choices=VIDEO_FORMATS,
                   help="with --video: the file format (default mp4)")
    g.add_argument("--dump-every", type=int, default=5, metavar="N",
                   help="with --dump-bev: dump every N-th step (default 5)")


def outputs_from_args(args: argparse.Namespace) -> tuple[OutputOptions | None, str | None]:
    """(options, problem)."""
    try:
        sumo = parse_sumo_outputs(args.sumo_output) if args.sumo_output is not None else ()
    except ValueError as exc:
        return None, str(exc)
    if args.dump_every < 1:
        return None, f"--dump-every {args.dump_every}: expected a whole number of steps >= 1"
    if args.video_format and not args.video:
        return None, f"--video-format {args.video_format}: only with --video"
    video = (args.video_format or VIDEO_FORMATS[0]) if args.video else None
    return OutputOptions(sumo=sumo, keep_replay=args.keep_replay, trace=args.trace, video=video), None


def add_replay_parser(sub) -> None:
    """The ``replay`` sub-command."""
    p = sub.add_parser("replay", help="rerun one episode of a run folder (made with --keep-replay)",
                       description="Rerun one seed of a run folder through the same staging code, from the resolved "
                                   "scenario its run.json records, driving each ego with the commands the run recorded "
                                   "(no planner is asked), and compare its collisions with episodes.csv. Exit 0 when "
                                   "they match and every ego drove the recorded commands step for step, 1 when not, 2 "
                                   "on bad input or kept files that do not fit the record.")
    p.add_argument("run_dir", help="a run folder (the --out of 'react-cosim run ... --keep-replay')")
    p.add_argument("--seed", type=int, required=True, help="the seed to replay")
    p.add_argument("--gui", action="store_true", help="replay in sumo-gui (needs a display)")


def cmd_replay(args: argparse.Namespace) -> int:
    """``replay``: rerun a seed and report whether its collisions are the recorded ones."""
    from react_cosim.orchestrate import replay  # noqa: PLC0415 - loads the SUMO adapter

    if args.gui:
        from react_cosim.sim.display import display_problem  # noqa: PLC0415

        problem = display_problem()
        if problem:
            print(f"error: {problem}", file=sys.stderr)
            return 2
    from react_cosim.sim.adapter import GuiError  # noqa: PLC0415

    try:
        r = replay.replay(Path(args.run_dir), args.seed, gui=args.gui)
    except (ReplayError, GuiError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    for ego in sorted(set(r.recorded) | set(r.replayed)):
        rec, rep = r.recorded.get(ego), r.replayed.get(ego)
        left = (f" (it left the recorded commands at step {r.diverged[ego]}: the commands or the run do not fit "
                "together)") if ego in r.diverged else ""
        print(f"{ego}: recorded {_outcome(rec)}; replayed {_outcome(rep)}; "
              f"{'same' if rec == rep and not left else 'DIFFERENT'}{left}")
    return 0 if r.matches() else 1


def _outcome(o) -> str:
    if o is None:
        return "absent"
    collided, t_s, with_id = o  # as episodes.csv writes them
    return f"collision at {t_s} s with {with_id}" if collided == "1" else "no collision"
