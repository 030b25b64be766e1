"""The era_msgs typestore writes rosbag2 bags (MCAP and sqlite3) that rosbags and the independent
mcap + mcap-ros2-support reader both decode to the messages the live graph sent."""
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer

from era_ros.contract import convert, topics
from era_ros.bags.typestore import typestore
from tests.era_ros import samples


def sample_messages():
    return {
        topics.OBSERVATION: convert.observation_to_msg(samples.observation()),
        topics.TASK_INFO: convert.task_info_to_msg(samples.task_info()),
        topics.SIM_STATE: convert.sim_state_to_msg(samples.sim_state()),
        topics.REWARD: convert.reward_to_msg(samples.reward()),
        topics.ACTION: convert.action_to_msg(samples.vector_action()),
        topics.OBJECTS: convert.objects_to_msg("low-base-3-7f", 4, samples.objects()),
        topics.CAMERA: convert.image_to_msg(samples.image()),
    }


def msgtype(msg) -> str:
    module, name = type(msg).__module__.split(".")[0], type(msg).__name__
    return f"{module}/msg/{name}"


def write_bag(path, plugin):
    """Write rclpy-serialised CDR, exactly what a live recorder receives from DDS."""
    ts = typestore()
    msgs = sample_messages()
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        for i, (topic, msg) in enumerate(msgs.items()):
            conn = writer.add_connection(f"/env0/{topic}", msgtype(msg), typestore=ts)
            writer.write(conn, 1_000_000_000 + i, serialize_message(msg))
    return msgs


@pytest.mark.parametrize("plugin", [StoragePlugin.MCAP, StoragePlugin.SQLITE3])
def test_rosbags_round_trip(tmp_path, plugin):
    sent = write_bag(tmp_path / "bag", plugin)
    seen = {}
    with AnyReader([tmp_path / "bag"], default_typestore=typestore()) as reader:
        for conn, _, raw in reader.messages():
            topic = conn.topic.removeprefix("/env0/")
            # rosbags decodes it with the typestore...
            decoded = reader.deserialize(raw, conn.msgtype)
            # ...and rclpy decodes the stored bytes back into the message that was sent
            seen[topic] = (decoded, deserialize_message(bytes(raw), type(sent[topic])))
    assert seen.keys() == sent.keys()
    for topic, (decoded, back) in seen.items():
        assert back == sent[topic], topic
    obs_rosbags = seen[topics.OBSERVATION][0]
    assert np.array_equal(obs_rosbags.image.data.reshape(224, 224, 3), samples.image())
    assert obs_rosbags.instruction == samples.observation().instruction
    assert list(seen[topics.ACTION][0].vector) == list(samples.vector_action().vector)


def test_independent_mcap_reader(tmp_path):
    write_bag(tmp_path / "bag", StoragePlugin.MCAP)
    (mcap_file,) = (tmp_path / "bag").glob("*.mcap")
    decoded = {}
    with open(mcap_file, "rb") as f:
        for _schema, channel, _message, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            decoded[channel.topic.removeprefix("/env0/")] = msg
    obs = decoded[topics.OBSERVATION]
    want = samples.observation()
    assert obs.episode_id == want.episode_id and obs.step == want.step and obs.feedback == want.feedback
    assert np.array_equal(np.frombuffer(bytes(obs.image.data), np.uint8).reshape(224, 224, 3), want.image)
    assert [o.name for o in obs.objects] == [o.name for o in want.objects]
    assert list(obs.objects[0].grid) == list(want.objects[0].grid)
    assert list(decoded[topics.ACTION].vector) == list(samples.vector_action().vector)
    assert decoded[topics.ACTION].parse_error == samples.vector_action().parse_error
    info = decoded[topics.TASK_INFO]
    assert [(s.id, s.name) for s in info.skills] == [(s.id, s.name) for s in samples.task_info().skills]
    state = decoded[topics.SIM_STATE]
    assert list(state.subgoals_satisfied) == samples.sim_state().subgoals_satisfied
    assert decoded[topics.REWARD].total == samples.reward().total


def test_typestore_hashes_match_rosidl():
    """rosidl writes the RIHS01 hash of each type next to its .msg; ours must agree or bags mismatch."""
    import json

    from era_ros.bags.typestore import msgs_share_dir
    ts = typestore()
    for path in sorted((msgs_share_dir() / "msg").glob("*.json")):
        want = json.loads(path.read_text())["type_hashes"][0]
        assert ts.hash_rihs01(want["type_name"]) == want["hash_string"]
