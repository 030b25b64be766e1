"""A reader that discovery matches late in an episode still gets every turn of it from the durable topics."""
import subprocess
import sys
import time

import rclpy
from era_msgs.msg import AgentAction
from rclpy.executors import SingleThreadedExecutor

from era_ros.contract import topics

LONGEST_EPISODE = 30   # the high level's step limit (sim_node/high_level/sim.py)


def take_until(node, done, seconds: float = 20.0) -> bool:
    """Spin the reader's node until `done()` or the time is up; whether it got there."""
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + seconds
    while not done() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    executor.shutdown()
    return done()


def test_a_reader_created_after_a_whole_episode_receives_all_its_actions():
    rclpy.init()
    try:
        writer_node = rclpy.create_node("durable_writer")
        reader_node = rclpy.create_node("late_reader")
        pub = writer_node.create_publisher(AgentAction, topics.ACTION, topics.QOS[topics.ACTION])
        for step in range(LONGEST_EPISODE):
            pub.publish(AgentAction(episode_id="late-join", step=step, kind="none"))
        got: list[int] = []
        reader_node.create_subscription(AgentAction, topics.ACTION, lambda m: got.append(m.step),
                                        topics.READER_QOS[topics.ACTION])
        take_until(reader_node, lambda: len(got) >= LONGEST_EPISODE)
        assert got == list(range(LONGEST_EPISODE))
    finally:
        rclpy.shutdown()


def test_a_burst_from_one_writer_does_not_push_another_writers_message_out_of_a_reader():
    """The reader does not spin while 1,000 stale actions arrive after the one real answer (a busy
    executor in the fault suite's storm). With a keep-last reader of the writers' depth the answer is
    evicted and never sent again; the readers' keep-all profile holds it until it is taken."""
    rclpy.init()
    try:
        node = rclpy.create_node("burst")
        got: list[str] = []
        node.create_subscription(AgentAction, topics.ACTION, lambda m: got.append(m.episode_id),
                                 topics.READER_QOS[topics.ACTION])
        agent = node.create_publisher(AgentAction, topics.ACTION, topics.QOS[topics.ACTION])
        storm = node.create_publisher(AgentAction, topics.ACTION, topics.QOS[topics.ACTION])
        deadline = time.monotonic() + 20
        while min(agent.get_subscription_count(), storm.get_subscription_count()) < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        agent.publish(AgentAction(episode_id="real", step=0, kind="none"))
        for step in range(1000):
            storm.publish(AgentAction(episode_id="stale", step=step % 15, kind="none"))
        time.sleep(1.0)   # every sample has reached the reader's queue before anything is taken
        assert take_until(node, lambda: "real" in got), \
            f"the real answer was lost; the reader took {len(got)} stale actions"
    finally:
        rclpy.shutdown()


FLOOD = """
import sys, time
import era_ros, rclpy
from era_msgs.msg import AgentAction
from era_ros.contract import topics
rclpy.init()
node = rclpy.create_node("flood", namespace=sys.argv[1])
pub = node.create_publisher(AgentAction, topics.ACTION, topics.QOS[topics.ACTION])
while pub.get_subscription_count() < 1:
    time.sleep(0.01)
print("matched", flush=True)
for step in range(int(sys.argv[2])):
    pub.publish(AgentAction(episode_id="stale", step=step % 15, kind="none"))
print("sent", flush=True)
time.sleep(5.0)   # keep the writer up while the reader drains and the protocol repairs
"""


def test_an_answer_from_the_readers_own_process_survives_a_flood_that_fills_the_reader():
    """The storm's shape: a driver whose expert runs in its own process is sent more stale actions than
    a keep-all reader holds (5,000) while its executor is busy, and then the expert answers. With FastDDS's
    intra-process delivery on, the refused answer and every later one from that writer were lost for good."""
    ns = "/durability_flood"
    rclpy.init()
    flood = None
    try:
        node = rclpy.create_node("driver", namespace=ns)
        got: list[str] = []
        node.create_subscription(AgentAction, topics.ACTION, lambda m: got.append(m.episode_id),
                                 topics.READER_QOS[topics.ACTION])
        expert = rclpy.create_node("expert", namespace=ns)
        answer = expert.create_publisher(AgentAction, topics.ACTION, topics.QOS[topics.ACTION])
        flood = subprocess.Popen([sys.executable, "-c", FLOOD, ns, "8000"], stdout=subprocess.PIPE, text=True)
        assert flood.stdout.readline().strip() == "matched"
        assert flood.stdout.readline().strip() == "sent"
        time.sleep(0.5)   # the flood has reached the reader and filled it
        answer.publish(AgentAction(episode_id="real", step=0, kind="none"))
        assert take_until(node, lambda: "real" in got), \
            f"the expert's answer was lost; the reader took {len(got)} stale actions"
    finally:
        if flood is not None:
            flood.kill()
            flood.wait()
        rclpy.shutdown()
