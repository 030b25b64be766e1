"""Child process for the transport tests: publishes every sample message (and serves reset) over DDS
until it is told to stop with SIGINT."""
import sys

from era_msgs.srv import Reset
from rclpy.node import Node

from era_ros.contract import convert, topics
from era_ros.graph.node_runtime import run_node
from tests.era_ros import samples


class SamplePublisher(Node):
    def __init__(self):
        super().__init__("sample_publisher")
        types = topics.message_types()
        self.msgs = {
            topics.OBSERVATION: convert.observation_to_msg(samples.observation()),
            topics.CAMERA: convert.image_to_msg(samples.image()),
            topics.OBJECTS: convert.objects_to_msg("low-base-3-7f", 4, samples.objects()),
            topics.TASK_INFO: convert.task_info_to_msg(samples.task_info()),
            topics.SIM_STATE: convert.sim_state_to_msg(samples.sim_state()),
            topics.REWARD: convert.reward_to_msg(samples.reward()),
            "action_skill": convert.action_to_msg(samples.skill_action()),
            "action_vector": convert.action_to_msg(samples.vector_action()),
        }
        msg_type = {**types, "action_skill": types[topics.ACTION], "action_vector": types[topics.ACTION]}
        self.pubs = {t: self.create_publisher(msg_type[t], t, topics.QOS.get(t, topics.TURN_QOS)) for t in self.msgs}
        self.create_service(Reset, topics.RESET, self.on_reset)
        self.create_timer(0.1, self.tick)

    def tick(self):
        for t, m in self.msgs.items():
            self.pubs[t].publish(m)

    def on_reset(self, request, response):
        response.ok = True
        response.message = f"{request.subset}/{request.index}/{request.split}/{request.seed}"
        response.observation = self.msgs[topics.OBSERVATION]
        return response


def main(args=None):
    return run_node(SamplePublisher, args, "sample_publisher", __doc__)


if __name__ == "__main__":
    sys.exit(main())
