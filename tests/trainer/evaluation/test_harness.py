"""The evaluation harness's figures and tables, and how it shares episodes among graphs (ROS-free; the
harness through real graphs is tests/integration/test_expert_graph.py and test_epl_success.py)."""
import time

import pytest

from era_ros.graph.episode_client import EpisodeResult, run_spread, subset_summary
from trainer.evaluation.harness import main_table, subset_averages


def rates(**kw):
    return {name: {"success_rate": rate} for name, rate in kw.items()}


def test_all_five_subsets_give_seen_unseen_and_the_five_subset_average():
    got = subset_averages(rates(base=0.9, complex=0.6, visual=0.3, common=0.5, spatial=0.1))
    assert got == pytest.approx({"seen": 0.6, "unseen": 0.3, "avg": 0.48})


def test_a_partial_run_reports_only_the_averages_it_has_all_subsets_for():
    assert subset_averages(rates(common=0.5, spatial=0.25)) == {"unseen": 0.375}
    assert subset_averages(rates(base=1.0)) == {}


def test_the_main_table_has_the_seeds_columns_and_leaves_unrun_subsets_empty():
    table = main_table({"m": {"avg": 0.5, "subsets": {"base": {"success_rate": 0.75}, "spatial": {"success_rate": 0.0}}}})
    head, rule, row = table.strip().split("\n")
    assert head == "| model | Avg | Base | Complex | Visual | Common | Spatial |"
    assert row == "| m | 50.0 | 75.0 |  |  |  | 0.0 |"


def episode(subset, index, success, steps, **kw):
    return EpisodeResult(f"{subset}-{index}", subset, index, "task", success, steps, rewards=[1.0] * steps, **kw)


def test_progress_is_the_share_of_subgoals_reached_and_full_on_success():
    assert episode("base", 0, False, 3, subgoals=4, subgoals_reached=1).progress == 0.25
    assert episode("base", 0, True, 3, subgoals=4, subgoals_reached=3).progress == 1.0
    assert episode("base", 0, False, 3).progress == 0.0   # a driver that names no subgoals


def test_the_subset_summary_rates_refused_and_unparsable_turns_over_all_turns():
    rs = [episode("base", 0, True, 2, prompt_tokens=[100, 300]),
          episode("base", 1, False, 6, invalid=6, unparsable=3, prompt_tokens=[200] * 6)]
    got = subset_summary({"base": rs})["base"]
    assert got["success_rate"] == 0.5 and got["mean_steps"] == 4.0 and got["mean_return"] == 4.0
    assert got["invalid_rate"] == 6 / 8 and got["unparsable_rate"] == 3 / 8
    assert got["input_tokens"] == 1600 / 8
    assert subset_summary({"base": [episode("base", 0, True, 2)]})["base"]["input_tokens"] is None


class Graph:
    """Stands in for one namespace's EpisodeClient; run_spread sees nothing else of it."""

    def __init__(self, name, fails=False):
        self.name, self.fails, self.ran = name, fails, []

    def run_episode(self, subset, index, split, **options):
        if self.fails:
            time.sleep(0.005)
            raise RuntimeError(f"{self.name} failed on {subset}/{index}")
        time.sleep(0.01 * (index % 3))   # uneven episode lengths, so the graphs interleave
        self.ran.append((subset, index))
        return episode(subset, index, index % 2 == 0, index + 1)


def test_run_spread_shares_episodes_out_and_returns_them_as_one_graph_would():
    graphs = [Graph("a"), Graph("b"), Graph("c")]
    seen = []
    spread = run_spread(graphs, ["base", "common"], 5, "eval", 2, on_episode=seen.append)
    alone = run_spread([Graph("d")], ["base", "common"], 5, "eval", 2)
    assert {s: [(r.index, r.success, r.steps) for r in rs] for s, rs in spread.items()} == \
        {s: [(r.index, r.success, r.steps) for r in rs] for s, rs in alone.items()}
    assert [r.index for r in spread["base"]] == [2, 3, 4, 5, 6]
    assert all(g.ran for g in graphs) and sum(len(g.ran) for g in graphs) == 10 == len(seen)


def test_run_spread_raises_a_graphs_error_after_the_others_finish_their_episode():
    graphs = [Graph("a", fails=True), Graph("b")]
    with pytest.raises(RuntimeError, match="a failed on base/"):
        run_spread(graphs, ["base"], 6, "eval")
    assert sum(len(g.ran) for g in graphs) < 6
