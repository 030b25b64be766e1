"""`era replay`: play recorded bags back onto live topics.

Replay publishes a bag's raw messages again, with the QoS of the contract, optionally under another
namespace, with the original timing, a rate factor, as fast as the subscribers acknowledge them, or in
lock step with an agent: the next observation waits for the agent's action on the previous one, as the
simulator would, so a recorded episode drives an agent node whatever its speed.

In lock step an episode's task info goes out before its first observation, as a driver sends them. A bag
need not hold them in that order: the recorder's subscription to the latched task info can be matched a
few turns into the episode on a busy machine, and the agent cannot answer an observation without it.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from rosbags.highlevel import AnyReader

from era_ros.bags.reader import BagError, split_topic
from era_ros.bags.typestore import typestore
from era_ros.report import add_report_command, at_least, report
from era_ros.contract import topics


def replay(args) -> int:
    import rclpy
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.serialization import deserialize_message

    from era_ros.bags.recorder import message_class

    rclpy.init()
    node = rclpy.create_node("replay")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    publishers, sent = {}, 0
    answered: set[tuple[str, int]] = set()
    answer_topics: dict[int, str] = {}   # lockstep: observation connection -> the action topic answering it

    def wait_for_answer(obs, topic: str) -> None:
        """Lock step: hold the next observation until the agent acted on this one."""
        if obs.done:
            return
        deadline = time.monotonic() + args.ack_timeout
        while (obs.episode_id, obs.step) not in answered:
            if time.monotonic() > deadline:
                raise BagError(f"no action on {topic} for {obs.episode_id}/{obs.step} within {args.ack_timeout:.0f} s")
            executor.spin_once(timeout_sec=0.05)

    try:
        with AnyReader([Path(args.bag)], default_typestore=typestore()) as reader:
            conns = []
            for c in reader.connections:
                namespace, base = split_topic(c.topic)
                if args.topics and base not in args.topics and c.topic not in args.topics:
                    continue
                name = topics.join(args.namespace, base) if args.namespace else c.topic
                publishers[c.id] = node.create_publisher(message_class(c.msgtype), name,
                                                         topics.QOS.get(base, topics.TURN_QOS))
                conns.append(c)
                if args.mode == "lockstep" and base == topics.OBSERVATION:
                    answer_topics[c.id] = name[: -len(topics.OBSERVATION)] + topics.ACTION
                    node.create_subscription(message_class("era_msgs/msg/AgentAction"), answer_topics[c.id],
                                             lambda m: answered.add((m.episode_id, m.step)),
                                             topics.READER_QOS[topics.ACTION])
            if not conns:
                raise BagError(f"{args.bag}: no topic to replay")
            deadline = time.monotonic() + args.wait
            while any(p.get_subscription_count() < args.subscribers for p in publishers.values()) \
                    and time.monotonic() < deadline:
                time.sleep(0.05)  # give late subscribers a chance before the first message goes out
            task_infos = {}   # lockstep: episode id -> (connection, raw task info) not yet sent
            info_ids = {c.id for c in conns if split_topic(c.topic)[1] == topics.TASK_INFO} if answer_topics else set()
            for conn, _stamp, raw in reader.messages(connections=[c for c in conns if c.id in info_ids]):
                info = deserialize_message(bytes(raw), message_class(conn.msgtype))
                task_infos.setdefault(info.episode_id, (conn, raw))
            start_wall, start_bag = time.monotonic(), None
            pending = None   # lockstep: the last observation sent, whose answer the next one waits for
            for conn, stamp, raw in reader.messages(connections=conns):
                if conn.id in info_ids:
                    info = deserialize_message(bytes(raw), message_class(conn.msgtype))
                    if task_infos.pop(info.episode_id, None) is None:
                        continue   # already sent ahead of its episode's first observation
                if conn.id in answer_topics:
                    obs = deserialize_message(bytes(raw), message_class(conn.msgtype))
                    if pending:
                        wait_for_answer(*pending)
                        pending = None
                    if obs.episode_id in task_infos:
                        info_conn, info_raw = task_infos.pop(obs.episode_id)
                        info_pub = publishers[info_conn.id]
                        info_pub.publish(bytes(info_raw))
                        sent += 1
                        # Two topics are two DDS writers: publishing in order does not make them arrive in
                        # order, and a reader matched late gets the task info after the observation.
                        if not info_pub.wait_for_all_acked(Duration(seconds=args.ack_timeout)):
                            print(f"era replay: warning: the task info of {obs.episode_id} was not acknowledged "
                                  f"within {args.ack_timeout:.0f} s; sending its first observation anyway",
                                  file=sys.stderr)
                if args.mode == "timed":
                    start_bag = stamp if start_bag is None else start_bag
                    delay = start_wall + (stamp - start_bag) / 1e9 / args.rate - time.monotonic()
                    if delay > 0:
                        time.sleep(delay)
                pub = publishers[conn.id]
                pub.publish(bytes(raw))   # raw CDR: rclpy publishes serialized bytes as they are
                if args.mode == "fast":
                    pub.wait_for_all_acked(Duration(seconds=args.ack_timeout))
                sent += 1
                if conn.id in answer_topics:
                    pending = (obs, answer_topics[conn.id])
            if pending:
                wait_for_answer(*pending)
    except BagError as exc:
        print(f"era replay: error: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:
        print(f"era replay: error: cannot replay {args.bag}: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    finally:
        time.sleep(args.linger)  # latched topics stay available a moment for late joiners
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    report(f"Replayed {sent} messages from {args.bag}", ["messages"], [[sent]], {"messages": sent}, args.json)
    return 0


def register(subparsers) -> None:
    r = add_report_command(subparsers, "replay", replay, "publish a bag back onto live topics", __doc__, "messages.")
    r.add_argument("bag", help="bag folder")
    r.add_argument("--namespace", default="", help="publish under this namespace instead of the recorded one")
    r.add_argument("--topics", nargs="+", help="only these topics (relative names, e.g. observation task_info)")
    r.add_argument("--mode", choices=["timed", "fast", "lockstep"], default="timed",
                   help="timed: original timing divided by --rate; fast: each message as soon as every "
                        "subscriber acknowledged the previous one; lockstep: each observation waits for "
                        "the agent's action on the previous one (on the namespace's action topic)")
    r.add_argument("--rate", type=float, default=1.0, help="timed mode: speed factor (2 = twice as fast)")
    r.add_argument("--wait", type=float, default=10.0, help="seconds to wait for subscribers before starting")
    r.add_argument("--subscribers", type=at_least(0), default=1,
                   help="subscribers each topic should have before starting")
    r.add_argument("--ack-timeout", type=float, default=10.0,
                   help="fast mode: seconds to wait for acknowledgements; lockstep: for each action and "
                        "for the acknowledgement of each task info")
    r.add_argument("--linger", type=float, default=1.0, help="seconds to stay up after the last message")
