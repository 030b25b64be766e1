"""Every validity rule of the EB-ALFRED system prompt, on states built by hand in a real scene."""
import pytest

from tests.sim_node.helpers import physics_digest, skill_action


@pytest.fixture()
def episode(high_sim):
    high_sim.reset("base", 0)
    scene = high_sim.scene
    objs = [t for t in scene.things.values() if t.pickable and not t.is_receptacle
            and scene.place_of(t) in ("CounterTop", "DiningTable", "SideTable")]
    return high_sim, scene, objs[0], objs[1]


def do(sim, name):
    return sim.step(skill_action(sim, name))


def invalid(sim, name, reason):
    before, held = physics_digest(sim), sim.scene.held
    obs = do(sim, name)
    assert obs.feedback == f"Last action is invalid. {reason}" and not obs.last_action_valid
    assert physics_digest(sim) == before and sim.scene.held == held
    return obs


def move_into(scene, thing, receptacle):
    scene.grab(thing, [])
    scene.release(scene.free_spot(thing, scene.things[receptacle]))


def test_skill_set_format(episode):
    sim, scene, a, _ = episode
    names = [s.name for s in sim.skills()]
    assert [s.id for s in sim.skills()] == list(range(len(names)))
    assert "find a Fridge" in names and f"pick up the {a.name}" in names and "open the Fridge" in names
    assert names.count("put down the object in hand") == 1 and "drop the object in hand" in names
    assert "turn on the DeskLamp" in names and "turn off the Faucet" in names and "find a Cabinet_2" in names
    assert not any(n == "pick up the Fridge" or n == "open the Apple" for n in names)
    assert sim.info.skills == sim.skills()


def test_pick_up_rules(episode):
    sim, scene, a, b = episode
    invalid(sim, f"pick up the {a.name}", f"{a.name} is not close to the robot")
    assert do(sim, f"find a {a.name}").feedback == "Last action executed successfully."
    assert do(sim, f"pick up the {a.name}").last_action_valid and scene.held == a.name
    do(sim, f"find a {b.name}")
    invalid(sim, f"pick up the {b.name}", f"Robot is currently holding {a.name}")


def test_pick_up_from_a_closed_receptacle(episode):
    sim, scene, a, _ = episode
    move_into(scene, a, "Cabinet")
    do(sim, f"find a {a.name}")
    assert scene.robot_place == "Cabinet"
    invalid(sim, f"pick up the {a.name}", f"{a.name} is inside the closed Cabinet")
    assert do(sim, "open the Cabinet").last_action_valid
    assert do(sim, f"pick up the {a.name}").last_action_valid


def test_put_down_and_drop_rules(episode):
    sim, scene, a, _ = episode
    invalid(sim, "put down the object in hand", "Robot is not holding any object")
    invalid(sim, "drop the object in hand", "Robot is not holding any object")
    do(sim, f"find a {a.name}")
    do(sim, f"pick up the {a.name}")
    do(sim, "find a Fridge")
    invalid(sim, "put down the object in hand", "Fridge is closed")
    do(sim, "open the Fridge")
    assert do(sim, "put down the object in hand").last_action_valid
    assert scene.in_receptacle(a.name, "Fridge") and scene.held == ""
    do(sim, f"pick up the {a.name}")
    assert do(sim, "drop the object in hand").last_action_valid
    assert scene.place_of(a) == a.name and scene.position(a)[2] < 0.2      # on the floor


def test_open_close_rules(episode):
    sim, scene, _, _ = episode
    invalid(sim, "open the Fridge", "Fridge is not close to the robot")
    do(sim, "find a Fridge")
    invalid(sim, "close the Fridge", "Fridge is already closed")
    assert do(sim, "open the Fridge").last_action_valid and scene.is_open("Fridge")
    invalid(sim, "open the Fridge", "Fridge is already open")
    assert do(sim, "close the Fridge").last_action_valid and not scene.is_open("Fridge")


def test_toggle_rules(episode):
    sim, scene, _, _ = episode
    invalid(sim, "turn on the DeskLamp", "DeskLamp is not close to the robot")
    do(sim, "find a DeskLamp")
    invalid(sim, "turn off the DeskLamp", "DeskLamp is already turned off")
    assert do(sim, "turn on the DeskLamp").last_action_valid and scene.is_toggled("DeskLamp")
    invalid(sim, "turn on the DeskLamp", "DeskLamp is already turned on")


def test_slice_rules_and_state_changes(high_sim):
    high_sim.reset("base", 0)
    scene = high_sim.scene
    food = next(t for t in scene.things.values() if t.sliceable)
    move_into(scene, food, "SinkBasin")
    invalid(high_sim, f"slice the {food.name}", f"{food.name} is not close to the robot")
    do(high_sim, f"find a {food.name}")
    assert do(high_sim, f"slice the {food.name}").last_action_valid and scene.has_state(food.name, "isSliced")
    invalid(high_sim, f"slice the {food.name}", f"{food.name} is already sliced")
    assert not scene.has_state(food.name, "isClean")
    do(high_sim, "find a Faucet")
    do(high_sim, "turn on the Faucet")
    assert scene.has_state(food.name, "isClean")
