"""The nodes of one environment namespace, as `era launch` reads them: the one place that says which
executables make up the graph that data collection, evaluation, PPO and the benchmarks start, and with
which parameters. Names only: the nodes are started by their console scripts, so era_ros imports none of
the packages that provide them."""
from __future__ import annotations

SIM, EXPERT, AGENT, REWARD = "era-sim-node", "era-expert-node", "era-agent-node", "era-reward-node"
ACTORS = ("agent", "expert", "caller")


def environment_nodes(suite: str, image_size: int, actor: str = "agent", *, sim_params: dict | None = None,
                      agent_params: dict | None = None, reward_params: dict | None = None,
                      reward: bool = True) -> list[dict]:
    """The node list of one namespace. ``actor`` says who answers the observations: the agent node running
    a model ("agent"), the simulator's scripted expert, which lives inside the simulator's process because
    it plans from the ground truth ("expert"), or the program that starts the graph ("caller": PPO's
    trainer, a recorder of resets). ``reward`` False leaves the reward node out (nothing is acted on)."""
    if actor not in ACTORS:
        raise ValueError(f"unknown actor {actor!r} (one of {', '.join(ACTORS)})")
    sim = {"suite": suite, "image_size": image_size} | (sim_params or {})
    nodes = [{"name": "sim_node", "executable": EXPERT if actor == "expert" else SIM, "parameters": sim}]
    if actor == "agent":
        nodes.append({"name": "agent_node", "executable": AGENT, "parameters": agent_params or {}})
    if reward:
        nodes.append({"name": "reward_node", "executable": REWARD} | ({"parameters": reward_params}
                                                                     if reward_params else {}))
    return nodes
