"""EB-ALFRED's skills: the numbered skill set of an episode, and each skill's validity rules and effect.

The rules are the system prompt's, checked in the order it states them; an invalid skill changes nothing
and says why (the seed's wording: "Robot is currently holding Plate"). "Close to" means standing at the
object's place: the robot gets there with find, and a held object is always close.
"""
from __future__ import annotations

from era_ros.contract.action_space import Skill, skill_name
from sim_node.high_level import predicates
from sim_node.high_level.scene import HouseScene, Thing

Command = tuple[str, str]       # (verb, instance); put down and drop have no instance


def skill_text(command: Command) -> str:
    return skill_name(*command)


def commands(scene: HouseScene) -> list[Command]:
    """The episode's skill set in EB-ALFRED's order: all finds, pick ups, put down, drop, then the
    receptacle and device skills."""
    things = list(scene.things.values())
    out: list[Command] = [("find", t.name) for t in things]
    out += [("pick up", t.name) for t in things if t.pickable]
    out += [("put down", ""), ("drop", "")]
    out += [(verb, t.name) for verb in ("open", "close") for t in things if t.openable]
    out += [(verb, t.name) for verb in ("turn on", "turn off") for t in things if t.toggleable]
    out += [("slice", t.name) for t in things if t.sliceable]
    return out


def skill_set(cmds: list[Command]) -> list[Skill]:
    return [Skill(i, skill_text(c)) for i, c in enumerate(cmds)]


class SkillRunner:
    def __init__(self, scene: HouseScene, special: dict[str, str]):
        self.scene = scene
        self.special = special      # the instances that clean / heat / cool: sink, faucet, microwave, fridge

    def run(self, command: Command) -> str | None:
        verb, name = command
        handler = {"find": self._find, "pick up": self._pick_up, "put down": self._put_down, "drop": self._drop,
                   "open": self._open, "close": self._close, "turn on": self._turn_on, "turn off": self._turn_off,
                   "slice": self._slice}[verb]
        reason = handler(self.scene.things[name]) if name else handler()
        if reason is None:
            self._state_changes()
        return reason

    def near(self, t: Thing) -> bool:
        s = self.scene
        return t.name in s.carried() or s.place_of(t) == s.robot_place

    # ------------------------------------------------------------------ skills
    def _find(self, t: Thing) -> str | None:
        s = self.scene
        if t.name in s.carried():
            return None
        s.robot_place = s.place_of(t)
        container = s.container_of(t)
        s.robot_target = t.name if t.is_receptacle else (container.name if container else "")
        s.go_to(s.robot_place, t)
        return None

    def _pick_up(self, t: Thing) -> str | None:
        s = self.scene
        if not t.pickable:
            return f"{t.name} cannot be picked up"
        if s.held:
            return f"Robot is currently holding {s.held}"
        if not self.near(t):
            return f"{t.name} is not close to the robot"
        closed = [f for f in s.things.values() if f.openable and s.inside(t, f) and not s.joint_is_open(f)]
        if closed:
            return f"{t.name} is inside the closed {closed[0].name}"
        contents = [o for o in s.things.values() if o.pickable and t.is_receptacle and s.inside(o, t)]
        s.grab(t, contents)
        return None

    def _receptacle(self) -> Thing | None:
        """Where put down puts the held object: what the last find was for, if it is still here and not
        in the hand, else the fixture the robot stands at."""
        s = self.scene
        for name in (s.robot_target, s.robot_place):
            t = s.things.get(name)
            if t is not None and t.is_receptacle and name not in s.carried() and s.place_of(t) == s.robot_place:
                return t
        return None

    def _put_down(self) -> str | None:
        s = self.scene
        if not s.held:
            return "Robot is not holding any object"
        r = self._receptacle()
        if r is None:
            return "There is no receptacle close to the robot"
        if r.openable and not s.joint_is_open(r):
            return f"{r.name} is closed"
        spot = s.free_spot(s.things[s.held], r)
        if spot is None:
            return f"There is no free space in {r.name}"
        s.release(spot)
        return None

    def _drop(self) -> str | None:
        if not self.scene.held:
            return "Robot is not holding any object"
        self.scene.release(None)
        return None

    def _door(self, t: Thing, open_: bool) -> str | None:
        s = self.scene
        if not t.openable:
            return f"{t.name} cannot be {'opened' if open_ else 'closed'}"
        if not self.near(t):
            return f"{t.name} is not close to the robot"
        if s.joint_is_open(t) == open_:
            return f"{t.name} is already {'open' if open_ else 'closed'}"
        s.actuate(t, open_)
        return None

    def _open(self, t: Thing) -> str | None:
        return self._door(t, True)

    def _close(self, t: Thing) -> str | None:
        return self._door(t, False)

    def _switch(self, t: Thing, on: bool) -> str | None:
        s = self.scene
        word = "on" if on else "off"
        if not t.toggleable:
            return f"{t.name} cannot be turned {word}"
        if not self.near(t):
            return f"{t.name} is not close to the robot"
        if s.toggled[t.name] == on:
            return f"{t.name} is already turned {word}"
        s.set_toggled(t.name, on)
        return None

    def _turn_on(self, t: Thing) -> str | None:
        return self._switch(t, True)

    def _turn_off(self, t: Thing) -> str | None:
        return self._switch(t, False)

    def _slice(self, t: Thing) -> str | None:
        s = self.scene
        if not t.sliceable:
            return f"{t.name} cannot be sliced"
        if not self.near(t):
            return f"{t.name} is not close to the robot"
        if t.name in s.states["isSliced"]:
            return f"{t.name} is already sliced"
        s.states["isSliced"].add(t.name)
        s.p.changeVisualShape(t.body, -1, rgbaColor=list(t.object.sliced_rgba))
        return None

    def _state_changes(self) -> None:
        s, sp = self.scene, self.special
        objects = [t.name for t in s.things.values() if t.pickable]
        for obj, state in predicates.state_changes(s, objects, sp["sink"], sp["faucet"], sp["microwave"], sp["fridge"]):
            s.states[state].add(obj)
