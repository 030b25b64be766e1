"""`era bag info`: topics, message counts, episodes and duration of recorded bags."""
from __future__ import annotations

import sys
from pathlib import Path

from rosbags.highlevel import AnyReader

from era_ros.bags.reader import BagError, read_bag, unfinished
from era_ros.bags.recover import register as register_recover
from era_ros.bags.typestore import typestore
from era_ros.report import add_report_command, report


def info(args) -> int:
    rows, data, code = [], {}, 0
    for path in args.bags:
        try:
            if unfinished(Path(path)):
                raise BagError(f"unfinished (no metadata.yaml: its recorder was stopped without closing it); "
                               f"`era bag recover {path}` rewrites it into a readable bag")
            with AnyReader([Path(path)], default_typestore=typestore()) as reader:
                counts = {c.topic: c.msgcount for c in reader.connections}
                duration = (reader.end_time - reader.start_time) / 1e9 if reader.message_count else 0.0
            episodes = read_bag(path)
        except Exception as exc:   # whatever a damaged file makes the readers raise: say it, go on with the rest
            print(f"era bag info: error: cannot read bag {path}: {str(exc).splitlines()[0] if str(exc) else exc!r}",
                  file=sys.stderr)
            code = 2
            continue
        complete = [e for e in episodes if e.complete]
        data[str(path)] = {"topics": counts, "messages": sum(counts.values()), "duration_s": duration,
                           "episodes": len(episodes), "complete_episodes": len(complete),
                           "successful_episodes": sum(e.success for e in complete)}
        for topic, n in sorted(counts.items()):
            rows.append([str(path), topic, n])
        rows.append([str(path), f"= {len(episodes)} episodes ({len(complete)} complete, "
                     f"{sum(e.success for e in complete)} successful), {duration:.1f} s", sum(counts.values())])
    if rows:   # no table when no bag could be read: the error lines say it all
        report("Bag contents", ["bag", "topic", "messages"], rows, data, args.json)
    return code


def register(subparsers) -> None:
    p = subparsers.add_parser("bag", help="inspect recorded bags, recover unfinished ones")
    sub = p.add_subparsers(dest="bag_command", required=True)
    i = add_report_command(sub, "info", info, "topics, counts, episodes and duration of bags", __doc__,
                           "{bag: {topics, messages, duration_s, episodes, complete_episodes, successful_episodes}}.")
    i.add_argument("bags", nargs="+", help="bag folders")
    register_recover(sub)
