"""`era experiment`: the tables from finished cells, and a rerun that finds every cell done runs nothing
(the graph-driving stages are exercised by `make test-slow`'s toy run)."""
import json

import pytest

from era_ros.cli.main import main
from trainer.pipeline.ablations import EXPERIMENTS, markdown, slug, summary


def result(seen, heldout, tokens=None):
    def part(rate):
        return {"subsets": {"base": {"success_rate": rate, "mean_return": 4 * rate - 3, "input_tokens": tokens}}}

    return {"seen": part(seen), "eval": part(heldout)}


def test_the_summary_keeps_each_seed_and_their_mean():
    rows = summary({"turn": {0: result(1.0, 0.2, 900), 1: result(0.5, 0.0, 1100)}})
    assert rows["turn"]["seen"] == {"per_seed": [1.0, 0.5], "mean": 0.75, "return": 0.0}   # returns +1 and -1
    assert rows["turn"]["eval"]["mean"] == pytest.approx(0.1) and rows["turn"]["input_tokens"] == 1000
    assert rows["turn"]["eval"]["return"] == pytest.approx(-2.6)
    line = markdown("gae", rows).splitlines()[2]
    assert line == "| turn | 2 | 75 % (100, 50) | 10 % (20, 0) | +0.00 / -2.60 | 1000 |"


def test_cell_files_are_named_apart():
    for cells in EXPERIMENTS.values():   # one folder per experiment
        names = [slug(c) for c in cells]
        assert len(set(names)) == len(names) and all(n.replace("_", "").isalnum() and "__" not in n for n in names)


def test_a_rerun_with_every_cell_done_runs_nothing_and_writes_the_tables(tmp_path, capsys):
    work = tmp_path / "gae"
    (work / "cells").mkdir(parents=True)
    (work / "demos.json").write_text("{}")   # the demonstrations stage, done
    for seed in (0, 1):
        for i, cell in enumerate(EXPERIMENTS["gae"]):
            (work / "cells" / f"{slug(cell)}_s{seed}.json").write_text(json.dumps(result(0.1 * i, 0.0, 500)))
    assert main(["experiment", "gae", "--out", str(tmp_path), "--seeds", "0,1", "--max-new-tokens", "64",
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(data["cells"]) == set(EXPERIMENTS["gae"])
    turn = list(EXPERIMENTS["gae"]).index("turn-level (ERA)")
    assert data["cells"]["turn-level (ERA)"]["seen"]["mean"] == pytest.approx(0.1 * turn)
    assert (work / "plot.png").stat().st_size > 0 and "| bi-level | 2 |" in (work / "table.md").read_text()
