import json

from sim_node import cli


def test_experts_cli_prints_a_table_and_json(capsys):
    assert cli.main(["experts", "--suite", "high", "--subset", "base", "--episodes", "2", "--json"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    data = json.loads(out[-1])
    assert data["high"]["base"]["episodes"] == 2 and data["high"]["base"]["success_rate"] == 1.0
    assert any(line.startswith("high") and "base" in line for line in out)


def test_bench_cli_reports_each_suite(capsys):
    assert cli.main(["bench", "sim", "--episodes", "1", "--image-size", "32", "--json"]) == 0
    data = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for suite in ("low", "high"):
        assert data[suite]["reset_s"] > 0 and data[suite]["render_ms"] > 0 and data[suite]["actions"] > 0


def test_plans_are_solved_training_episodes_that_replay_to_success(tmp_path, capsys):
    from era_ros.contract.messages import KIND_SKILL, AgentAction
    from sim_node.suites import make_simulator

    out = tmp_path / "plans.jsonl"
    assert cli.main(["plans", "-o", str(out), "--episodes", "3", "--first-index", "4", "--subsets", "base",
                     "complex", "--json"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["plans"] == 3
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert [(r["subset"], r["index"], r["split"]) for r in rows] == [("base", 4, "train"), ("complex", 5, "train"),
                                                                     ("base", 6, "train")]
    sim = make_simulator("high", 16)
    for r in rows:
        info, obs = sim.reset(r["subset"], r["index"], "train")
        assert info.instruction == r["instruction"] and len(r["actions"]) >= 2
        assert r["skills"] == [[s.id, s.name] for s in info.skills]
        ids = {s.name: s.id for s in info.skills}
        for step, name in enumerate(r["actions"]):
            obs = sim.step(AgentAction(info.episode_id, step, name, KIND_SKILL, skill_id=ids[name], skill_name=name,
                                       parse_ok=True))
            assert obs.last_action_valid, (r, step, obs.feedback)
        assert obs.success and obs.step == len(r["actions"])
    sim.close()
