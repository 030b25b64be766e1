"""`era eval`'s flags: agent node parameters read as `ros2 run` reads them."""
import pytest

from era_ros.errors import InputError
from trainer.commands.eval import agent_parameters


def test_agent_parameters_read_values_as_ros2_run_does_and_refuse_a_pair_without_the_separator():
    assert agent_parameters(["sampling.temperature:=0.7", "context.history_steps:=none", "tiny_size:=xs"]) == \
        {"sampling.temperature": 0.7, "context.history_steps": "none", "tiny_size": "xs"}
    with pytest.raises(InputError, match="NAME:=VALUE"):
        agent_parameters(["sampling.temperature=0.7"])
