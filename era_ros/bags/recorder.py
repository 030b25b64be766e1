"""`era record`: write a namespace's topics to a rosbag2 bag (MCAP by default, sqlite3 on request).

rosbag2 itself is not available as a wheel, so this is a small rclpy recorder: raw (CDR) subscriptions
handed straight to a rosbags Writer, with the message definitions embedded (from the same typestore that
registers era_msgs) and each topic's QoS in the metadata. The contract's topics are subscribed at start
(their types are known), anything else under the namespace as it appears. SIGINT or SIGTERM closes the
bag properly, so it is always readable; the messages written per topic are printed at the end.

Every topic is read keeping every message (keep-all history), whatever the writer's depth: a recorder
that falls behind for a moment (a flush, a busy CPU) must not have a keep-last reader cache overwrite the
turns it has not yet written; that lost whole observations under a loaded test suite. The recorder also
publishes, latched on `recorder/status`, how many writers each of its subscriptions has matched, so that a
program starting a run can wait until the recorder reads every writer it sees itself
(era_ros.bags.recording): a writer matched only after its episodes were over would leave them out.

A recorder can also die without closing (SIGKILL, a power cut). rosbags keeps up to 1 MiB of an MCAP
chunk in memory and a sqlite3 bag in one transaction until close, so such a death would lose up to a
megabyte, or with sqlite3 everything. The recorder therefore flushes every `--flush-period` seconds (1 s):
it closes the MCAP chunk and flushes the file, or commits the sqlite3 transaction. A kill then loses the
messages of the last flush period and those still queued for writing (on a loaded machine the recorder can
lag several episodes behind the graph), and `era bag recover` turns the rest into a readable bag.
"""
from __future__ import annotations

import importlib
import sys
import time
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer

from era_ros.contract import topics
from era_ros.bags.typestore import typestore
from era_ros.report import add_report_command, report

STORAGE = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
STATUS = "recorder/status"   # the recorder's own topic under its namespace: matched writers per topic
STATUS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)


def recording_qos(writer: QoSProfile) -> QoSProfile:
    """The writer's reliability and durability, with a keep-all history: nothing is dropped on our side."""
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=writer.reliability, durability=writer.durability)


def flush(writer: Writer) -> None:
    """Put what was written so far on disk (rosbags' own writers only do at close; pinned rosbags 0.11)."""
    storage = writer.storage
    if isinstance(storage, McapWriter):
        if storage.chunk.bio.tell():
            storage.close_chunk()
        storage.bio.flush()
    elif isinstance(storage, Sqlite3Writer):
        storage.conn.commit()


def message_class(msgtype: str):
    """'era_msgs/msg/Observation' -> the rclpy message class."""
    package, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def bag_qos(q: QoSProfile) -> Qos:
    zero = QosTime(0, 0)
    return Qos(history=QosHistory.KEEP_ALL if q.history == HistoryPolicy.KEEP_ALL else QosHistory.KEEP_LAST,
               depth=q.depth,
               reliability=QosReliability.RELIABLE if q.reliability == ReliabilityPolicy.RELIABLE
               else QosReliability.BEST_EFFORT,
               durability=QosDurability.TRANSIENT_LOCAL if q.durability == DurabilityPolicy.TRANSIENT_LOCAL
               else QosDurability.VOLATILE,
               deadline=zero, lifespan=zero, liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=zero,
               avoid_ros_namespace_conventions=False)


class Recorder(Node):
    def __init__(self, writer: Writer, namespace: str, only: list[str] | None, scan_period: float = 0.5,
                 flush_period: float = 1.0):
        super().__init__("recorder", namespace=namespace or "/")
        self.writer = writer
        self.prefix = (namespace.rstrip("/") + "/") if namespace and namespace != "/" else "/"
        self.only = set(only) if only else None
        self.store = typestore()
        self.counts: dict[str, int] = {}
        self.connections = {}
        self.subscriptions_by_topic = {}
        self.status = self.create_publisher(DiagnosticArray, topics.join(namespace, STATUS), STATUS_QOS)
        self.matched: dict[str, int] | None = None
        for base, cls in topics.message_types().items():
            name = self.prefix + base
            if self.only is None or base in self.only or name in self.only:
                self.add(name, f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}", topics.QOS[base])
        self.create_timer(scan_period, self.discover)
        self.create_timer(0.1, self.publish_matched)
        if flush_period > 0:
            self.create_timer(flush_period, lambda: flush(self.writer))

    def add(self, name: str, msgtype: str, qos: QoSProfile) -> None:
        if msgtype not in self.store.fielddefs:
            self.get_logger().warn(f"skipping {name}: type {msgtype} is unknown to the bag typestore")
            self.connections[name] = None
            return
        conn = self.writer.add_connection(name, msgtype, typestore=self.store, offered_qos_profiles=[bag_qos(qos)])
        self.connections[name] = conn
        self.counts[name] = 0
        self.subscriptions_by_topic[name] = self.create_subscription(
            message_class(msgtype), name, lambda raw, c=conn: self.write(c, raw), recording_qos(qos), raw=True)

    def write(self, conn, raw: bytes) -> None:
        self.writer.write(conn, self.get_clock().now().nanoseconds, raw)
        self.counts[conn.topic] += 1

    def publish_matched(self) -> None:
        """The writers each subscription has matched, whenever that changes."""
        matched = {name: sub.get_publisher_count() for name, sub in self.subscriptions_by_topic.items()}
        if matched == self.matched:
            return
        self.matched = matched
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name=self.get_fully_qualified_name(),
                                  message="matched writers per recorded topic",
                                  values=[KeyValue(key=name, value=str(n)) for name, n in matched.items()])
        self.status.publish(DiagnosticArray(status=[status]))

    def discover(self) -> None:
        """Pick up topics of the namespace that are not in the contract (a driver's extras)."""
        for name, types in self.get_topic_names_and_types():
            if name in self.connections or not name.startswith(self.prefix) or name.startswith(self.prefix + "_"):
                continue
            if self.only is not None and name not in self.only and name[len(self.prefix):] not in self.only:
                continue
            if name.endswith("/rosout") or name.endswith("parameter_events") or name == self.status.topic_name:
                continue
            base = name[len(self.prefix):]
            self.add(name, types[0], topics.QOS.get(base, topics.TURN_QOS))


def record(out: Path, namespace: str, only: list[str] | None, storage: str, duration: float,
           flush_period: float = 1.0) -> dict[str, int]:
    writer = Writer(out, version=9, storage_plugin=STORAGE[storage])
    writer.open()
    rclpy.init()
    node = None
    executor = SingleThreadedExecutor()
    try:
        node = Recorder(writer, namespace, only, flush_period=flush_period)
        executor.add_node(node)
        node.get_logger().info(f"recording {len(node.connections)} topics of {node.prefix} to {out} ({storage})")
        deadline = time.monotonic() + duration if duration > 0 else None
        while rclpy.ok() and (deadline is None or time.monotonic() < deadline):
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        counts = dict(node.counts) if node else {}
        writer.close()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return counts


def run(args) -> int:
    out = Path(args.output or f"bags/recordings/era_{time.strftime('%Y%m%d_%H%M%S')}")
    if out.exists():
        print(f"era record: error: {out} already exists", file=sys.stderr)
        return 2
    out.parent.mkdir(parents=True, exist_ok=True)
    counts = record(out, args.namespace, args.topics, args.storage, args.duration, args.flush_period)
    report(f"Recorded {sum(counts.values())} messages to {out}", ["topic", "messages"],
           sorted(counts.items()), {"bag": str(out), "storage": args.storage, "messages": counts}, args.json)
    return 0


def register(subparsers) -> None:
    p = add_report_command(subparsers, "record", run, "record a namespace's topics to a rosbag2 bag", __doc__,
                           "bag, storage, messages{topic: count}.")
    p.add_argument("-o", "--output", help="bag folder to create (default bags/recordings/era_<time>)")
    p.add_argument("--namespace", default="/env0", help="namespace whose topics are recorded")
    p.add_argument("--topics", nargs="+", help="only these topics (names relative to the namespace, or absolute)")
    p.add_argument("--storage", choices=sorted(STORAGE), default="mcap", help="bag storage plugin")
    p.add_argument("--duration", type=float, default=0.0, help="stop after this many seconds (0: until SIGINT)")
    p.add_argument("--flush-period", type=float, default=1.0, help="seconds between flushes to disk: a killed "
                   "recorder loses at most this much (0: only at close)")
