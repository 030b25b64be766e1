"""The first closed loop through separate processes over DDS: observation -> actor -> action -> next
observation -> reward, with matching episode and step ids."""
from tests.integration.graph import running_graph


def test_expert_episode_through_the_graph(tmp_path):
    nodes = [{"name": "sim_node", "executable": "era-expert-node", "parameters": {"suite": "low", "image_size": 112}},
             {"name": "reward_node", "executable": "era-reward-node"}]
    with running_graph(tmp_path, nodes) as client:
        results = [client.run_episode("base", i) for i in (0, 1, 0)]   # a replayed episode is a new one
    assert len({r.episode_id for r in results}) == 3
    for r in results:
        assert r.success, r
        assert 0 < r.steps <= 15
        assert len(r.rewards) == r.steps            # one reward per executed turn, same episode id
        success_terms = [t[0] for t in r.reward_terms]
        assert success_terms[-1] == 3.0 and not any(success_terms[:-1])   # success is paid once, at the end
        assert all(abs(sum(t) - total) < 1e-9 for t, total in zip(r.reward_terms, r.rewards))
        assert r.feedback[-1].startswith("Last action was successful")

