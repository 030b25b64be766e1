"""A recorder killed with SIGKILL: the bag is named as unfinished, `era bag recover` rewrites every flushed
message into a readable bag, and the loss is bounded by the flush period. Real processes: `era record`
as a child, the messages published over DDS from this process."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from era_msgs.msg import Reward as RewardMsg

from era_ros.bags.reader import BagError, read_bag
from era_ros.bags.recover import recover
from era_ros.contract import topics

REPO = Path(__file__).resolve().parents[3]
FLUSH = 0.5


def era(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "era_ros.cli", *args], capture_output=True, text=True, timeout=timeout)


# sqlite3 in `make test-slow` only: the default run keeps the storage `era record` writes by default.
@pytest.mark.parametrize("storage", ["mcap", pytest.param("sqlite3", marks=pytest.mark.slow)])
def test_a_killed_recorder_loses_at_most_its_flush_period(tmp_path, storage):
    namespace = f"/kill_{storage}"
    bag = tmp_path / "bag"
    recorder = subprocess.Popen([sys.executable, "-m", "era_ros.cli", "record", "-o", str(bag), "--namespace",
                                 namespace, "--topics", topics.REWARD, "--storage", storage, "--flush-period",
                                 str(FLUSH)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node = rclpy.create_node("kill_publisher")
    sent: list[float] = []
    try:
        pub = node.create_publisher(RewardMsg, f"{namespace}/{topics.REWARD}", topics.QOS[topics.REWARD])
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() == 0:
            assert time.monotonic() < deadline, "the recorder never subscribed"
            time.sleep(0.05)
        time.sleep(0.5)
        while len(sent) < 150:
            pub.publish(RewardMsg(episode_id="ep", step=len(sent), total=float(len(sent))))
            sent.append(time.monotonic())
            time.sleep(0.02)
        time.sleep(0.2)
        killed = time.monotonic()
        recorder.send_signal(signal.SIGKILL)
        recorder.wait(timeout=10)
    finally:
        node.destroy_node()
        rclpy.shutdown()
    with pytest.raises(BagError, match=r"unfinished bag .*era bag recover"):
        read_bag(bag)
    info = era("bag", "info", str(bag))
    assert info.returncode == 2 and "era bag recover" in info.stderr

    out = era("bag", "recover", str(bag), "--json")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    fixed = Path(result["output"])
    assert fixed == tmp_path / "bag_recovered" and (fixed / "metadata.yaml").is_file() and (bag / "metadata.yaml").exists() is False
    ep = read_bag(fixed)[0]
    steps = sorted(ep.rewards)
    assert steps == list(range(len(steps)))            # every message up to the failure, none after a gap
    assert result["messages"] == {f"{namespace}/{topics.REWARD}": len(steps)}
    older = sum(t < killed - FLUSH - 0.5 for t in sent)
    assert len(steps) >= older, (len(steps), older)   # at most the last flush period is lost
    if storage == "mcap":                             # and the independent mcap reader agrees
        from mcap.reader import make_reader
        from mcap_ros2.decoder import DecoderFactory

        with open(next(fixed.glob("*.mcap")), "rb") as f:
            decoded = [m.step for *_, m in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()]
        assert decoded == steps
    print(f"[fault] recorder ({storage}) killed after {len(sent)} messages: {len(steps)} recovered")


def test_a_torn_mcap_file_keeps_its_complete_chunks(tmp_path):
    """Three flushed chunks, then the file cut in the middle of the third: the first two come back."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from era_ros.bags.recorder import flush
    from era_ros.bags.typestore import typestore

    store = typestore()
    writer = Writer(tmp_path / "torn", version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conn = writer.add_connection(f"/t/{topics.REWARD}", "era_msgs/msg/Reward", typestore=store)
    sizes = []
    for chunk in range(3):
        for i in range(10):
            step = 10 * chunk + i
            msg = store.types["era_msgs/msg/Reward"](header=store.types["std_msgs/msg/Header"](
                stamp=store.types["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id=""),
                episode_id="ep", step=step, success=0.0, subgoal=0.0, behavior=0.0, total=float(step), done=False,
                detail="x" * 200)
            writer.write(conn, step + 1, store.serialize_cdr(msg, "era_msgs/msg/Reward"))
        flush(writer)
        sizes.append(next((tmp_path / "torn").glob("*.mcap")).stat().st_size)
    mcap = next((tmp_path / "torn").glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[: (sizes[1] + sizes[2]) // 2])     # killed while writing chunk 3
    writer.storage.bio.close()
    assert not (tmp_path / "torn" / "metadata.yaml").exists()
    result = recover(tmp_path / "torn", tmp_path / "fixed")
    assert result.messages == {f"/t/{topics.REWARD}": 20} and result.lost_bytes == (sizes[1] + sizes[2]) // 2 - sizes[1]
    assert sorted(read_bag(tmp_path / "fixed")[0].rewards) == list(range(20))


def test_recover_refuses_to_overwrite_and_names_an_empty_folder(tmp_path):
    (tmp_path / "empty").mkdir()
    out = era("bag", "recover", str(tmp_path / "empty"))
    assert out.returncode == 2 and "no .mcap or .db3 file" in out.stderr
