"""``react-cosim import-net``: an OpenStreetMap extract or a SUMO network, prepared for scenarios."""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

from react_cosim.scenario.loader import SAFE_NAME
from react_cosim.scenario.model import FAMILIES


def add_parser(sub) -> None:
    """The ``import-net`` sub-command."""
    p = sub.add_parser(
        "import-net", help="prepare an OpenStreetMap extract or a SUMO network for scenarios",
        description="Import a road network into a folder for scenarios. --osm runs SUMO's netconvert with the "
                    "options for vehicle traffic (geometry nodes removed with the shape kept, ramps and junctions "
                    "guessed, traffic lights from OSM, roads open to passenger cars only) and polyconvert for the "
                    "building outlines that block line of sight; .osm.pbf is converted with osmium first. --net "
                    "copies an existing SUMO network (optionally with --buildings). XML input that declares a document "
                    "type (<!DOCTYPE, where entities are defined) is refused before any tool reads it. Writes "
                    "NAME.net.xml.gz (or the "
                    "network as given), NAME.poly.xml.gz, NAME.sumocfg for sumo-gui and network.json, and prints "
                    "what the network holds.")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--osm", metavar="FILE", help="an OpenStreetMap extract: .osm, .osm.gz or .osm.pbf")
    src.add_argument("--net", metavar="FILE", help="a SUMO network: .net.xml or .net.xml.gz")
    p.add_argument("--buildings", metavar="FILE", help="with --net: a SUMO polygon file (.poly.xml[.gz])")
    p.add_argument("--name", default=None, help="base name of the files (default: the input's name)")
    p.add_argument("--out", default=None, help="the folder to write (default: ./networks/NAME)")
    p.add_argument("--overwrite", action="store_true", help="replace --out when it exists")


def _stem(path: Path) -> str:
    from react_cosim.netimport.osm import NET_SUFFIXES, OSM_SUFFIXES  # noqa: PLC0415

    name = path.name
    for suffix in sorted(OSM_SUFFIXES + NET_SUFFIXES, key=len, reverse=True):  # .osm.pbf before .osm
        if name.lower().endswith(suffix):
            return name[: -len(suffix)] or "network"
    return path.stem


def cmd_import_net(args: argparse.Namespace) -> int:
    """Import, summarize; exit 2 on bad input or a failing SUMO tool (one line, nothing left behind)."""
    from react_cosim.netimport import osm, summary  # noqa: PLC0415

    src = Path(args.osm or args.net)
    try:
        kind = _import_input_kind(args, src)
        facts = None
        if kind == "net":  # read before anything is written; errors name the given files
            facts = summary.summarize(src, Path(args.buildings) if args.buildings else None)
        name = args.name or _stem(src)
        if not name or any(c in name for c in "/\\\0") or name.startswith("."):
            raise osm.NetImportError(f"--name {name!r}: expected a file name without slashes")
        out = Path(args.out) if args.out else Path.cwd() / "networks" / name
        if out.exists() and any(out.iterdir()) and not args.overwrite:
            raise osm.NetImportError(f"{out}: exists and is not empty (use --overwrite or another --out)")
        out.parent.mkdir(parents=True, exist_ok=True)
        done, facts = _import_into(out, src, kind, name, Path(args.buildings) if args.buildings else None, facts)
    except (osm.NetImportError, ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    _print_imported(src, out, kind, done, facts)
    return 0


def _import_input_kind(args: argparse.Namespace, src: Path) -> str:
    """The input's kind (``osm`` or ``net``) once the given files are checked: the kind the option
    names, present, and XML without a document type. NetImportError (one line) otherwise."""
    from react_cosim.netimport import osm  # noqa: PLC0415

    kind = osm.kind_of(src)
    if kind != ("osm" if args.osm else "net"):
        raise osm.NetImportError(f"{src}: {'--osm' if args.osm else '--net'} expects "
                                 f"{'an OpenStreetMap file' if args.osm else 'a SUMO network'}")
    if not src.is_file():
        raise osm.NetImportError(f"{src}: file not found")
    if args.buildings and not args.net:
        raise osm.NetImportError("--buildings goes with --net (an OSM import makes its own)")
    if args.buildings and not Path(args.buildings).is_file():
        raise osm.NetImportError(f"{args.buildings}: file not found")
    for xml_input in ([] if src.name.lower().endswith(".osm.pbf") else [src]) + (
            [Path(args.buildings)] if args.buildings else []):
        osm.check_xml_input(xml_input)  # no DTD (entities) reaches netconvert, polyconvert or SUMO
    return kind


def _import_into(out: Path, src: Path, kind: str, name: str, buildings: Path | None, facts):
    """Import ``src`` into ``out``: built in a sibling folder and moved into place at the end, so a
    failure leaves ``out`` as it was. ``facts``: the summary of a SUMO network read already (an OSM
    import is summarized here). Returns the imported files and the summary."""
    from react_cosim.netimport import osm, summary  # noqa: PLC0415

    work = Path(tempfile.mkdtemp(prefix=f".{name}.", dir=out.parent))
    os.chmod(work, 0o755)  # mkdtemp makes it private; the result is an ordinary folder
    try:
        if kind == "osm":
            done = osm.import_osm(src, work, name)
        else:
            done = osm.import_net(src, work, name, buildings)
        if kind == "osm":
            facts = summary.summarize(done.net, done.buildings)
        if kind == "osm":  # a derived database of OpenStreetMap data: the ODbL notice goes with it
            (work / "ATTRIBUTION.md").write_text(osm.attribution(src), encoding="utf-8")
        (work / "network.json").write_text(json.dumps(
            {"source": str(src.resolve()), "kind": kind, "net": done.net.name,
             "buildings": done.buildings.name if done.buildings else None, "sumocfg": done.sumocfg.name,
             "netconvert_options": list(osm.NETCONVERT_OSM_OPTIONS) if kind == "osm" else None,
             **facts.__dict__}, indent=2) + "\n", encoding="utf-8")
        if out.exists():
            shutil.rmtree(out)
        work.rename(out)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    return done, facts


def _print_imported(src: Path, out: Path, kind: str, done, facts) -> None:
    """What was imported: the network's summary, the files written and how to use them."""
    print(f"imported {src} into {out}/")
    for line in facts.lines():
        print(f"  {line}")
    net_rel = out / done.net.name
    print(f"  files           {done.net.name}" + (f", {done.buildings.name}" if done.buildings else "")
          + f", {done.sumocfg.name}, network.json" + (", ATTRIBUTION.md (ODbL)" if kind == "osm" else ""))
    print(f"next: in a scenario, network: {net_rel}" + (f" and buildings: {out / done.buildings.name}"
                                                        if done.buildings else "")
          + f"; view it with sumo-gui -c {out / done.sumocfg.name}")


def add_new_scenario_parser(sub) -> None:
    """The ``new-scenario`` sub-command."""
    p = sub.add_parser(
        "new-scenario", help="write a valid, commented scenario for any SUMO network",
        description="Write a scenario for NET: the ego's route (a shortest path FROM TO, or drawn with --seed), "
                    "background traffic along it, an incident at --incident-at-m along the route (rear_end: hidden "
                    "behind the van the ego follows, as in the packaged downtown scene; stalled_vehicle: in plain "
                    "view), and with --rsu auto a roadside unit covering it. The file says what was chosen and why, "
                    "and is validated before it is written.")
    p.add_argument("net", help="a SUMO network (.net.xml or .net.xml.gz), e.g. from 'react-cosim import-net'")
    p.add_argument("--buildings", default=None, metavar="FILE",
                   help="building outlines (.poly.xml[.gz]); default: NET's NAME.poly.xml[.gz] beside it, if any")
    p.add_argument("--family", default=None, choices=FAMILIES,
                   help="the scenario's family (default: the network folder's, else downtown with buildings, else other)")
    p.add_argument("--incident", default="rear_end", choices=("rear_end", "stalled_vehicle"),
                   help="rear_end (default): occluded, a car pulls out in front of the van the ego follows, which "
                        "rams it and stops dead ahead of the ego; stalled_vehicle: a vehicle stalls in the ego's lane "
                        "in plain view")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--route", nargs=2, metavar=("FROM", "TO"),
                   help="the ego's first and last edge (an id that starts with '-', as OpenStreetMap ids often do: "
                        "use --route-from=ID --route-to=ID)")
    g.add_argument("--route-from", default=None, metavar="EDGE", help="the first edge, with --route-to")
    g.add_argument("--random-route", action="store_true", help="draw the route with --seed (the default)")
    p.add_argument("--route-to", default=None, metavar="EDGE", help="the last edge, with --route-from")
    p.add_argument("--seed", type=int, default=0, help="generation seed for the random route (default 0)")
    p.add_argument("--incident-at-m", type=float, default=110.0,
                   help="distance of the incident from the ego's departure, on the route's first edge (default 110)")
    p.add_argument("--rsu", default="auto", choices=("auto", "none"), help="auto: one RSU covering the incident")
    p.add_argument("--vehicles-per-hour", type=int, default=300,
                   help="background traffic (default 300): along the route, or with --demand random over the network")
    p.add_argument("--demand", default="route", choices=("route", "random"),
                   help="route (default): a Poisson flow along the ego's route; random: trips between random edges "
                        "drawn per seed by SUMO's randomTrips.py and routed by duarouter (crossing traffic included)")
    p.add_argument("--check", type=int, default=None, metavar="N",
                   help="run the written scenario incident-free on seeds 0:N (nominal stack) and report collisions "
                        "and background vehicles stuck in a gridlock (default: 3 with --demand random, else 0)")
    p.add_argument("--check-incident", type=int, default=None, metavar="N",
                   help="before writing, run the nominal stack with the incident on calibration seeds 100000:100000+N "
                        "(never evaluation seeds); when it collides in fewer than 80%% of them, stage the scene closer "
                        "(a slower van, a shorter headway; the file says what changed) or, when no staging does, refuse "
                        "saying why the scene is survivable. At most 5 stagings x N episodes, each cut after the "
                        "incident (default: 10 for rear_end, 0 for stalled_vehicle; 0 skips it)")
    p.add_argument("--conditions", default="clear_noon", help="weather and light preset (default clear_noon)")
    p.add_argument("--name", default=None, help="scenario name (default: the --out file's stem)")
    p.add_argument("--out", required=True, help="the scenario file to write (.yaml)")
    p.add_argument("--overwrite", action="store_true", help="replace --out when it exists")


def _beside(net: Path) -> Path | None:
    """NET's ``NAME.poly.xml[.gz]`` beside it, when it holds building outlines."""
    from react_cosim.world import network  # noqa: PLC0415

    base = net.name.removesuffix(".gz").removesuffix(".net.xml")
    for cand in (net.parent / f"{base}.poly.xml.gz", net.parent / f"{base}.poly.xml"):
        if cand.is_file() and network.building_outlines(cand):
            return cand
    return None


def _validated(out: Path, text: str, keep: bool = False) -> Path:
    """Write ``text`` beside ``out`` and load it as a scenario; with ``keep`` move it onto ``out``,
    else remove it. GenerateError when it does not validate (nothing written)."""
    from react_cosim.netimport import generate  # noqa: PLC0415
    from react_cosim.scenario import ScenarioError  # noqa: PLC0415
    from react_cosim.scenario import load as load_scenario  # noqa: PLC0415

    tmp = out.with_name(f".{out.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    try:
        load_scenario(tmp)
        if keep:
            tmp.replace(out)
    except ScenarioError as exc:
        raise generate.GenerateError(f"the generated scenario does not validate (a bug; please report): "
                                     f"{' | '.join(exc.problems[:3])}") from None
    finally:
        tmp.unlink(missing_ok=True)
    return out


def _check_incident(out: Path, text_for, choice, seeds: int, staged: bool):
    """Calibrate the incident (``react_cosim.netimport.calibrate``) on scenario files written
    beside ``out`` and removed after; progress on stdout. ``staged``: the rear_end scene, whose
    stagings may change (a stalled vehicle has one)."""
    from react_cosim.netimport import calibrate, check, generate  # noqa: PLC0415
    from react_cosim.sim.sumotools import ToolError  # noqa: PLC0415

    stagings = len(generate.STAGINGS) if staged else 1
    cut_s = generate.check_cut_s(choice)
    print(f"check-incident: the nominal stack on calibration seeds {calibrate.seed_range(seeds)}, at most "
          f"{stagings} staging(s) x {seeds} episodes of at most {cut_s:.0f} s", flush=True)
    files: dict[int, Path] = {}

    def run(staging: int, seed: int):
        if staging not in files:
            files[staging] = out.with_name(f".{out.stem}.check{staging}.yaml")
            files[staging].write_text(text_for(staging), encoding="utf-8")
        return check.incident_episode(files[staging], seed, cut_s)

    def progress(trial, need):
        print(calibrate.trial_line(trial, need, generate.STAGINGS[trial.staging].change), flush=True)

    try:
        return calibrate.calibrate(run, seeds, stagings, progress)
    except (ToolError, RuntimeError) as exc:
        raise generate.GenerateError(f"the incident check could not run: {exc}") from None
    finally:
        for f in files.values():
            f.unlink(missing_ok=True)


def cmd_new_scenario(args: argparse.Namespace) -> int:
    """Choose, check the incident, write, validate; exit 2 naming the problem, 1 when the incident check
    finds the scene survivable (nothing written in either case)."""
    from react_cosim.netimport import generate  # noqa: PLC0415

    net = Path(args.net)
    out = Path(args.out)
    try:
        _check_new_scenario_files(args, net, out)
        _check_new_scenario_numbers(args)
        buildings = Path(args.buildings) if args.buildings else _beside(net)
        if buildings is not None and not buildings.is_file():
            raise generate.GenerateError(f"--buildings {buildings}: file not found")
        family = args.family or (net.parent.name if net.parent.name in generate.FAMILIES
                                 else "downtown" if buildings is not None else "other")
        choice = generate.choose(str(net), route=_route_arg(args), seed=args.seed,
                                 incident_at_m=args.incident_at_m)
        name = args.name or out.stem
        if not SAFE_NAME.fullmatch(name):
            raise generate.GenerateError(f"scenario name {name!r}: expected letters, digits, '_', '.' or '-' "
                                         "(give --name)")

        def text_for(staging: int, calibration: tuple[str, ...] = ()) -> str:
            return generate.scenario_text(net, buildings, out, choice, name=name, family=family,
                                          occluded=args.incident == "rear_end", rsu=args.rsu == "auto",
                                          conditions=args.conditions, seed=args.seed,
                                          vehicles_per_hour=args.vehicles_per_hour,
                                          random_demand=args.demand == "random", staging=generate.STAGINGS[staging],
                                          calibration=calibration)

        if not _write_checked(args, out, text_for, choice):
            return 1
    except (generate.GenerateError, ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # during the incident check: its files are removed as it unwinds
        print(f"interrupted: {out} not written", file=sys.stderr)
        return 130
    print(f"wrote {out}: route of {len(choice.route)} edges ({choice.route_length_m:.0f} m) from {choice.route[0]} to "
          f"{choice.route[-1]}, {args.incident} on {choice.incident_edge} at {choice.incident_pos_m:.0f} m, family "
          f"{family}, RSU {args.rsu}")
    checks = args.check if args.check is not None else (3 if args.demand == "random" else 0)
    if checks:
        rc = _check_incident_free(out, checks)
        if rc:
            return rc
    print(f"next: react-cosim validate {out}; react-cosim run {out} --planner rule --baseline nominal")
    return 0


def _check_new_scenario_files(args: argparse.Namespace, net: Path, out: Path) -> None:
    """GenerateError (one line) unless NET is a SUMO network file and --out a .yaml file that may be written."""
    from react_cosim.netimport import generate  # noqa: PLC0415

    if not net.is_file():
        raise generate.GenerateError(f"{net}: file not found")
    if not net.name.endswith((".net.xml", ".net.xml.gz")):
        raise generate.GenerateError(f"{net}: expected a SUMO network (.net.xml or .net.xml.gz)")
    if not out.name.endswith(".yaml"):
        raise generate.GenerateError(f"--out {out}: expected a .yaml file name")
    if out.exists() and not args.overwrite:
        raise generate.GenerateError(f"--out {out}: exists (use --overwrite)")


def _check_new_scenario_numbers(args: argparse.Namespace) -> None:
    """GenerateError (one line) for a condition preset, distance, traffic or seed count out of its range,
    or a half-given route."""
    from react_cosim.netimport import calibrate, generate  # noqa: PLC0415
    from react_cosim.scenario.conditions import PRESETS  # noqa: PLC0415

    if args.conditions not in PRESETS:
        raise generate.GenerateError(f"--conditions {args.conditions}: expected one of {', '.join(PRESETS)}")
    if not 20.0 <= args.incident_at_m <= 2000.0:
        raise generate.GenerateError(f"--incident-at-m {args.incident_at_m}: expected 20 to 2000 m")
    if not 0 <= args.vehicles_per_hour <= 3600:
        raise generate.GenerateError(f"--vehicles-per-hour {args.vehicles_per_hour}: expected 0 to 3600")
    if args.demand == "random" and args.vehicles_per_hour == 0:
        raise generate.GenerateError("--vehicles-per-hour 0: --demand random needs some traffic")
    if args.check is not None and not 0 <= args.check <= 100:
        raise generate.GenerateError(f"--check {args.check}: expected 0 to 100 seeds")
    if args.check_incident is not None and not 0 <= args.check_incident <= calibrate.MAX_SEEDS:
        raise generate.GenerateError(f"--check-incident {args.check_incident}: expected 0 to "
                                     f"{calibrate.MAX_SEEDS} seeds")
    if (args.route_from is None) != (args.route_to is None):
        raise generate.GenerateError("--route-from and --route-to go together")


def _route_arg(args: argparse.Namespace) -> tuple[str, str] | None:
    """The ego's first and last edge as given (--route or --route-from/--route-to), or None: drawn."""
    return tuple(args.route) if args.route else (args.route_from, args.route_to) if args.route_from else None


def _write_checked(args: argparse.Namespace, out: Path, text_for, choice) -> bool:
    """Validate the scene, run the incident check when asked (``--check-incident``; by default 10 seeds
    for rear_end) and write the staging it chose onto ``out``. False (nothing written, the refusal
    printed) when no staging makes the scene hard enough."""
    from react_cosim.netimport import calibrate, generate  # noqa: PLC0415

    out.parent.mkdir(parents=True, exist_ok=True)
    _validated(out, text_for(0))
    n_check = (args.check_incident if args.check_incident is not None
               else 10 if args.incident == "rear_end" else 0)
    text = text_for(0)
    if n_check:
        cal = _check_incident(out, text_for, choice, n_check, args.incident == "rear_end")
        if cal.chosen is None:
            what = "the hidden crash" if args.incident == "rear_end" else "the stalled vehicle in plain view"
            hint = "" if args.incident == "rear_end" else " (the default rear_end incident hides the crash)"
            print(f"error: {out}: not written: {calibrate.refusal(cal, choice.speed_mps, what)}{hint}",
                  file=sys.stderr)
            return False
        text = text_for(cal.chosen, calibrate.file_comments(cal, generate.STAGINGS[cal.chosen].change))
    _validated(out, text, keep=True)
    return True


def _check_incident_free(out: Path, checks: int) -> int:
    """Run the written scenario incident-free on ``checks`` seeds and print what it found: 0 when
    clean, 1 when not (a warning), 2 when the check could not run."""
    from react_cosim.netimport import check  # noqa: PLC0415
    from react_cosim.sim.sumotools import ToolError  # noqa: PLC0415

    try:
        found = check.incident_free(out, checks)
    except ToolError as exc:
        print(f"error: {out} is written, but its check could not run: {exc}", file=sys.stderr)
        return 2
    for line in found.lines():
        print(line)
    if not found.ok():
        print(f"warning: {out} is written, but its incident-free traffic is not clean (see above): lower "
              "--vehicles-per-hour, or pick another route", file=sys.stderr)
        return 1
    return 0
