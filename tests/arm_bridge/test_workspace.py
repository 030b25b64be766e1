"""The grid -> goal-frame mapping and the safety box, against the contract's units and pybullet's angles."""
from __future__ import annotations

import math

import numpy as np
import pybullet
import pytest

from arm_bridge.workspace import Workspace, quaternion_xyz
from era_ros.contract.action_space import grid_to_world


def test_a_goal_is_the_contract_position_shifted_by_the_origin():
    ws = Workspace(origin=(0.5, -0.2, -0.6), bounds_min=(-2, -2, -2), bounds_max=(2, 2, 2))
    goal = ws.goal([10, 50, 0, 60, 60, 60, 1])
    assert np.allclose(goal.position, grid_to_world([10, 50, 0]) + [0.5, -0.2, -0.6])
    assert np.allclose(goal.orientation, (0, 0, 0, 1)) and goal.gripper_open
    assert not ws.goal([10, 50, 0, 60, 60, 60, 0]).gripper_open
    assert ws.grid(goal.position) == (10, 50, 0)   # and back to the grid the model wrote


@pytest.mark.parametrize("angles", [(0.3, -1.1, 2.0), (math.pi, 0.0, 0.0), (0.1, 0.2, -3.0)])
def test_the_orientation_uses_the_fixed_xyz_convention_of_the_simulator(angles):
    assert np.allclose(quaternion_xyz(*angles), pybullet.getQuaternionFromEuler(angles), atol=1e-9)


def test_a_goal_outside_the_box_is_refused_naming_the_axis():
    ws = Workspace(bounds_min=(-0.3, -0.5, 0.6), bounds_max=(0.7, 0.5, 0.9))
    assert ws.violation(ws.goal([50, 50, 20, 60, 60, 60, 1])) is None          # z = 0.805
    reason = ws.violation(ws.goal([50, 50, 80, 60, 60, 60, 1]))                 # z = 1.405
    assert "z=1.405" in reason and "nothing was sent" in reason


def test_an_empty_box_is_a_configuration_error():
    with pytest.raises(ValueError, match="min < max"):
        Workspace(bounds_min=(0, 0, 1), bounds_max=(1, 1, 1))
