"""Helpers the simulator tests share: actions built from the skill set or a vector, and a digest of the
whole physics state (the determinism and "invalid changes nothing" checks compare it)."""
import hashlib

from era_ros.contract.messages import KIND_SKILL, KIND_VECTOR, AgentAction


def vector_action(sim, vector) -> AgentAction:
    return AgentAction(episode_id=sim.info.episode_id, step=sim.step_count, raw_text=str(list(vector)),
                       kind=KIND_VECTOR, vector=tuple(float(v) for v in vector), parse_ok=True)


def skill_action(sim, name: str) -> AgentAction:
    skill = next(s for s in sim.skills() if s.name == name)
    return AgentAction(episode_id=sim.info.episode_id, step=sim.step_count, raw_text=f"[{skill.id}, '{name}']",
                       kind=KIND_SKILL, skill_id=skill.id, skill_name=name, parse_ok=True)


def physics_digest(sim) -> str:
    """Every body's pose and velocity and every joint's state, bit for bit."""
    p, h = sim.p, hashlib.sha256()
    for i in range(p.getNumBodies()):
        body = p.getBodyUniqueId(i)
        pos, orn = p.getBasePositionAndOrientation(body)
        lin, ang = p.getBaseVelocity(body)
        h.update(repr((pos, orn, lin, ang)).encode())
        for j in range(p.getNumJoints(body)):
            h.update(repr(p.getJointState(body, j)[:2]).encode())
    return h.hexdigest()
