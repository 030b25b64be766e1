import numpy as np
import pybullet as pb
import pytest
from pybullet_utils.bullet_client import BulletClient

from sim_node.high_level.predicates import PREDICATES, Predicate, state_changes
from sim_node.high_level.scene import HouseScene


class FakeWorld:
    def __init__(self, inside=(), held="", opened=(), toggled=(), states=()):
        self.inside, self.held, self.opened = set(inside), held, set(opened)
        self.toggled, self.states = set(toggled), set(states)

    def in_receptacle(self, obj, receptacle):
        return (obj, receptacle) in self.inside

    def holding(self, obj):
        return self.held == obj

    def is_open(self, receptacle):
        return receptacle in self.opened

    def is_toggled(self, thing):
        return thing in self.toggled

    def has_state(self, obj, state):
        return (obj, state) in self.states


def test_every_predicate_on_hand_built_states():
    w = FakeWorld(inside={("Apple", "Cabinet_2")}, held="Mug", opened={"Fridge"}, toggled={"DeskLamp"},
                  states={("Apple", "isSliced"), ("Mug", "isClean"), ("Egg", "isHot"), ("Bread", "isCool")})
    assert Predicate("inReceptacle", ("Apple",), ("Cabinet", "Cabinet_2")).holds(w)
    assert not Predicate("inReceptacle", ("Apple",), ("Cabinet",)).holds(w)
    assert Predicate("inReceptacle", ("Apple", "Apple_2"), ("Cabinet_2",)).holds(w)
    assert Predicate("holding", ("Mug",)).holds(w) and not Predicate("holding", ("Apple",)).holds(w)
    assert Predicate("isOpen", ("Fridge",)).holds(w) and not Predicate("isOpen", ("Cabinet",)).holds(w)
    assert Predicate("isToggled", ("DeskLamp",)).holds(w) and not Predicate("isToggled", ("Faucet",)).holds(w)
    for obj, state in [("Apple", "isSliced"), ("Mug", "isClean"), ("Egg", "isHot"), ("Bread", "isCool")]:
        assert Predicate(state, (obj,)).holds(w) and not Predicate(state, ("Potato",)).holds(w)
    assert Predicate("inReceptacle", ("Apple",), ("Cabinet", "Cabinet_2")).text() == \
        "inReceptacle(Apple, any(Cabinet|Cabinet_2))"
    assert len(PREDICATES) == 8
    with pytest.raises(ValueError):
        Predicate("isWashed", ("Apple",))


def test_clean_hot_cool_come_from_the_situation():
    special = dict(sink="SinkBasin", faucet="Faucet", microwave="Microwave", fridge="Fridge")
    w = FakeWorld(inside={("Apple", "SinkBasin"), ("Egg", "Microwave"), ("Bread", "Fridge")})
    assert state_changes(w, ["Apple", "Egg", "Bread"], **special) == [("Bread", "isCool")]   # fridge closed
    w.toggled = {"Faucet", "Microwave"}
    w.opened = {"Fridge"}
    assert sorted(state_changes(w, ["Apple", "Egg", "Bread"], **special)) == [("Apple", "isClean"), ("Egg", "isHot")]


@pytest.fixture()
def house():
    p = BulletClient(pb.DIRECT)
    p.setGravity(0, 0, -9.81)
    scene = HouseScene(p)
    for name in ("CounterTop", "Fridge", "Drawer"):
        scene.add_fixture(name, name)
    yield scene
    p.disconnect()


def test_physical_in_receptacle_open_and_holding(house):
    rng = np.random.default_rng(0)
    apple = house.add_object("Apple", "Apple", "CounterTop", rng)
    egg = house.add_object("Egg", "Egg", "Drawer", rng)
    house.settle()
    assert house.in_receptacle("Apple", "CounterTop") and not house.in_receptacle("Apple", "Fridge")
    assert house.place_of(apple) == "CounterTop" and house.place_of(egg) == "Drawer"
    assert not house.is_open("Fridge") and not house.is_open("Drawer")
    house.actuate(house.things["Drawer"], True)
    assert house.is_open("Drawer") and house.in_receptacle("Egg", "Drawer")     # rode out with the drawer
    house.actuate(house.things["Fridge"], True)
    assert house.is_open("Fridge") and abs(house.joint_position(house.things["Fridge"])) > 1.0
    house.grab(apple, [])
    assert house.holding("Apple") and not house.in_receptacle("Apple", "CounterTop")
    spot = house.free_spot(apple, house.things["Fridge"])
    house.release(spot)
    assert house.in_receptacle("Apple", "Fridge") and not house.holding("Apple")
    house.actuate(house.things["Fridge"], False)
    assert not house.is_open("Fridge") and house.in_receptacle("Apple", "Fridge")
