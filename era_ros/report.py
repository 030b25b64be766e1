"""How every `era` command reports figures: a readable table, and with --json one JSON object last.

One helper so that all commands agree on the format scripts rely on (the JSON object is always the
final line of stdout, whatever was printed before it), and the flag type of their counts, so that a count
below its minimum is refused by the parser (one line, exit code 2) before anything starts.
"""
from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence


def progress(line: str) -> None:
    """A progress line, flushed at once: a run whose output goes to a log file (`nohup ... > log`) shows each
    episode as it ends, not a buffer's worth at exit."""
    print(line, flush=True)


def format_table(headers: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A plain fixed-width table; floats get 3 significant decimals."""
    def cell(v):
        return f"{v:.3f}" if isinstance(v, float) else str(v)

    text = [[cell(h) for h in headers]] + [[cell(v) for v in r] for r in rows]
    widths = [max(len(r[i]) for r in text) for i in range(len(headers))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in text]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def at_least(minimum: int):
    """An integer flag of at least ``minimum`` (`--episodes 0` is a usage error, not an empty run)."""
    def parse(text: str) -> int:
        value = int(text)
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be at least {minimum}, got {value}")
        return value

    parse.__name__ = f"integer >= {minimum}"
    return parse


def percent(value: float | None, missing: str = "n/a") -> str:
    """A rate as a whole percentage, or ``missing`` where there is none."""
    return missing if value is None else f"{value:.0%}"


def report(title: str, headers: Sequence[str], rows: Sequence[Sequence[object]], data: dict,
           as_json: bool, stream=None) -> None:
    """Print the table (always) and, when asked, the machine-readable object as the last line."""
    stream = stream or sys.stdout
    print(title, file=stream)
    print(format_table(headers, rows), file=stream)
    if as_json:
        print(json.dumps(data, sort_keys=True), file=stream)
    stream.flush()


def add_report_command(subparsers, name: str, func, help: str, doc: str, json_keys: str,
                       formatter_class=argparse.RawDescriptionHelpFormatter):
    """Add a sub-command that reports figures: its description is ``doc`` followed by the JSON keys it
    prints, laid out as written, and it takes ``--json``. Returns the parser for the command's own flags."""
    parser = subparsers.add_parser(name, help=help, description=f"{doc.rstrip()}\n\nJSON keys: {json_keys}",
                                   formatter_class=formatter_class)
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    parser.set_defaults(func=func)
    return parser
