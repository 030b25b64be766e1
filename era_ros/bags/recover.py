"""`era bag recover`: a readable bag from one whose recorder was killed (SIGKILL, a power cut).

rosbags writes metadata.yaml, and for MCAP the summary and footer, only when a bag is closed. A killed
recorder leaves neither, and every reader refuses the bag. What was flushed is still there: the MCAP
chunks written so far (`era record` closes one every flush period) or the sqlite3 rows committed so far.
`recover` reads those in order, stops at the first incomplete record, and writes them to a new bag,
never touching the old one, with a correct metadata.yaml. It reports how many messages it saved per
topic and how many bytes at the end it could not use.
"""
from __future__ import annotations

import sqlite3
import sys
from dataclasses import dataclass, field
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import parse_qos

from era_ros.bags.typestore import typestore
from era_ros.report import add_report_command, report

class RecoverError(RuntimeError):
    """A folder that holds nothing recoverable; the message names it."""


@dataclass
class Recovered:
    storage: str
    messages: dict[str, int] = field(default_factory=dict)   # per topic, in the new bag
    lost_bytes: int = 0                                       # at the end of the old file, unusable
    error: str = ""                                           # what stopped the read ('' = clean end)


@dataclass
class _Topic:
    name: str
    msgtype: str
    qos: str          # offered_qos_profiles, as the bag stored them


def _mcap_messages(path: Path, out: Recovered):
    """(topic, timestamp, data) of every complete chunk, in file order; schemas and channels on the way."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, _Topic] = {}
    size, used = path.stat().st_size, 0
    with path.open("rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    schema = schemas.get(record.schema_id)
                    channels[record.id] = _Topic(record.topic, schema.name if schema else "",
                                                 record.metadata.get("offered_qos_profiles", ""))
                elif isinstance(record, Message):
                    yield channels[record.channel_id], record.log_time, record.data
                used = f.tell()
        except (McapError, EOFError, ValueError, KeyError, OSError) as exc:   # the torn end of the file
            out.error = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
        else:
            used = size
    out.lost_bytes = size - used if out.error else 0


def _sqlite_messages(path: Path, out: Recovered):
    """(topic, timestamp, data) of every committed row, in time order."""
    try:
        db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        topics = {tid: _Topic(name, msgtype, qos) for tid, name, msgtype, qos in
                  db.execute("SELECT id, name, type, offered_qos_profiles FROM topics")}
        for tid, stamp, data in db.execute("SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id"):
            yield topics[tid], stamp, bytes(data)
    except sqlite3.DatabaseError as exc:
        out.error = f"sqlite3: {exc}"


def recover(bag: str | Path, output: str | Path) -> Recovered:
    bag, output = Path(bag), Path(output)
    if output.exists():
        raise RecoverError(f"{output} already exists")
    files = sorted(bag.glob("*.mcap")) or sorted(bag.glob("*.db3"))
    if not files:
        raise RecoverError(f"{bag}: no .mcap or .db3 file to recover")
    storage = "mcap" if files[0].suffix == ".mcap" else "sqlite3"
    out = Recovered(storage)
    writer = Writer(output, version=9, storage_plugin=StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3)
    writer.open()
    store, connections = typestore(), {}
    try:
        for path in files:
            for topic, stamp, data in (_mcap_messages if storage == "mcap" else _sqlite_messages)(path, out):
                if topic.name not in connections:
                    connections[topic.name] = writer.add_connection(   # the recorder's own typestore
                        topic.name, topic.msgtype, typestore=store, offered_qos_profiles=parse_qos(topic.qos))
                writer.write(connections[topic.name], stamp, data)
                out.messages[topic.name] = out.messages.get(topic.name, 0) + 1
    finally:
        writer.close()
    return out


def run(args) -> int:
    output = Path(args.output or f"{Path(args.bag).as_posix().rstrip('/')}_recovered")
    try:
        result = recover(args.bag, output)
    except RecoverError as exc:
        print(f"era bag recover: error: {exc}", file=sys.stderr)
        return 2
    saved = sum(result.messages.values())
    tail = (f"; the last {result.lost_bytes} bytes of the old file were an incomplete record ({result.error})"
            if result.lost_bytes else f"; the read stopped early: {result.error}" if result.error else "")
    report(f"Recovered {saved} messages from {args.bag} ({result.storage}) -> {output}{tail}", ["topic", "messages"],
           sorted(result.messages.items()), {"bag": str(args.bag), "output": str(output), "storage": result.storage,
                                             "messages": result.messages, "lost_bytes": result.lost_bytes,
                                             "error": result.error}, args.json)
    return 0


def register(sub) -> None:
    p = add_report_command(sub, "recover", run, "rewrite a bag whose recorder was killed into a readable one",
                           __doc__, "bag, output, storage, messages{topic: count}, lost_bytes, error.")
    p.add_argument("bag", help="the unfinished bag folder (left as it is)")
    p.add_argument("-o", "--output", help="bag folder to write (default BAG_recovered)")
