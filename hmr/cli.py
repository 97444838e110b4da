"""The `hmr` command: run scenarios through the ROS 2 graph, check them, summarise and replay bags."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .scenario import ScenarioError, load

REPO = Path(__file__).resolve().parents[1]


def cmd_check(args: argparse.Namespace) -> int:
    sc = load(args.scenario, args.set or [])
    sys.stdout.write(sc.to_yaml())
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from .launcher import Launcher, prepare_bag_dir
    from .summary import format_summary
    overrides = list(args.set or [])
    if args.mode:
        overrides.append(f"mode={args.mode}")
    sc = load(args.scenario, overrides)  # validated before any process starts
    bag = Path(args.bag) if args.bag else REPO / "bags" / sc.name
    try:
        prepare_bag_dir(bag, args.overwrite)
    except FileExistsError as e:
        print(f"hmr run: {e}", file=sys.stderr)
        return 2
    result = Launcher(sc, bag, quiet=args.quiet, domain_id=args.domain_id).run()
    if result.summary is not None:
        print(format_summary(result.summary))
        print(f"bag                 {bag}  (summary.json, logs/, params/)")
    if result.exit_code != 0:
        print(f"hmr run: {result.reason}", file=sys.stderr)
    return result.exit_code


def cmd_summary(args: argparse.Namespace) -> int:
    from .summary import compute, format_summary
    bag = Path(args.bag)
    sc = load(bag / "scenario.yaml")
    s = compute(bag, sc, stats_dir=bag / "stats")
    print(json.dumps(s, indent=1) if args.json else format_summary(s))
    return 0


def cmd_play(args: argparse.Namespace) -> int:
    from .player import play
    return play(Path(args.bag), rate=args.rate, loop=args.loop, start_s=args.start, topics=args.topics,
                domain_id=args.domain_id, publish_clock=not args.no_clock, wait_for=args.wait_for, delay_s=args.delay)


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="hmr", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a scenario through the node graph and record it")
    r.add_argument("scenario", help="scenario YAML (see ros_ws/scenarios/)")
    r.add_argument("--bag", help="bag directory (default: bags/<scenario name>)")
    r.add_argument("--mode", choices=("lockstep", "realtime"), help="override the scenario's mode")
    r.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario key (repeatable)")
    r.add_argument("--overwrite", action="store_true", help="replace an existing bag directory")
    r.add_argument("--quiet", action="store_true", help="no progress lines")
    r.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID (default: a free one, held for the run)")
    r.set_defaults(func=cmd_run)
    c = sub.add_parser("check", help="validate a scenario and print it with every default filled in")
    c.add_argument("scenario")
    c.add_argument("--set", action="append", metavar="KEY=VALUE")
    c.set_defaults(func=cmd_check)
    s = sub.add_parser("summary", help="summarise a recorded bag")
    s.add_argument("bag")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_summary)
    p = sub.add_parser("play", help="publish a bag's topics again (with /clock from the bag)")
    p.add_argument("bag")
    p.add_argument("--rate", type=float, default=1.0, help="playback speed factor")
    p.add_argument("--loop", action="store_true")
    p.add_argument("--start", type=float, default=0.0, help="start offset into the bag [s]")
    p.add_argument("--topics", nargs="*", help="only these topics")
    p.add_argument("--no-clock", action="store_true", help="do not publish /clock")
    p.add_argument("--delay", type=float, default=0.5, help="seconds to wait after creating publishers (and --wait-for)")
    p.add_argument("--wait-for", action="append", metavar="TOPIC", help="wait until TOPIC has a subscriber before playing (repeatable)")
    p.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID to publish on (default: $ROS_DOMAIN_ID or a free one)")
    p.set_defaults(func=cmd_play)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except ScenarioError as e:
        print(f"hmr: invalid scenario: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
