"""The umbrella `era` command.

Like ros2cli, it knows no verbs itself: every package registers its own under the entry-point group
``era.commands`` (a callable ``register(subparsers)`` that adds a sub-parser and sets ``func``), so era_ros
never imports sim_node or trainer. ``func(args)`` returns the process exit code.
"""
from __future__ import annotations

import argparse
import signal
import sys
from importlib.metadata import entry_points

from era_ros.errors import InputError, RunStopped
from era_ros.offline import stay_offline


def load_verbs(group: str, subparsers) -> None:
    """Let every installed package add its verbs of `group` to `subparsers`."""
    for ep in sorted(entry_points(group=group), key=lambda e: e.name):
        try:
            register = ep.load()
        except ImportError as exc:  # one broken plugin must not take every other verb down with it
            print(f"era: warning: cannot load '{ep.name}' ({ep.value}): {exc}", file=sys.stderr)
            continue
        register(subparsers)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="era", description="ERA on ROS 2: nodes, data, training, benchmarks.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    load_verbs("era.commands", sub)
    return parser


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    stay_offline()   # before any verb imports transformers
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    # SIGTERM stops a command as Ctrl-C does, so its clean-up runs: the graphs it started are stopped,
    # not orphaned (commands whose rclpy handles its own signals replace this). SIGINT is set as well: a
    # command started in the background by a non-interactive shell inherits it ignored, and `kill -INT`
    # would do nothing (seen in a test run started with `nohup ... &`).
    previous = {signum: signal.signal(signum, _interrupt) for signum in (signal.SIGINT, signal.SIGTERM)}
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"era {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except RunStopped as exc:   # its first line says what stopped the run; the rest is a log's end
        print(f"era {args.command}: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    finally:   # a caller of main() in its own process gets its handlers back
        for signum, handler in previous.items():
            signal.signal(signum, handler)


if __name__ == "__main__":
    sys.exit(main())
