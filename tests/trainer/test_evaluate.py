"""The summary columns of `era eval`: the paper's seen / unseen / Avg success rates."""
import pytest

from trainer.evaluate import subset_averages


def rates(**kw):
    return {name: {"success_rate": rate} for name, rate in kw.items()}


def test_all_five_subsets_give_seen_unseen_and_the_five_subset_average():
    got = subset_averages(rates(base=0.9, complex=0.6, visual=0.3, common=0.5, spatial=0.1))
    assert got == pytest.approx({"seen": 0.6, "unseen": 0.3, "avg": 0.48})


def test_a_partial_run_reports_only_the_averages_it_has_all_subsets_for():
    assert subset_averages(rates(common=0.5, spatial=0.25)) == {"unseen": 0.375}
    assert subset_averages(rates(base=1.0)) == {}
