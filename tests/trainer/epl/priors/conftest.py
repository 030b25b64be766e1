"""The recorded episodes every prior is built from (the session's bags, tests/trainer/conftest.py)."""
import pytest

from era_ros.bags.reader import read_bag


@pytest.fixture(scope="module")
def episodes(recorded_bags):
    return {level: read_bag(bag) for level, bag in recorded_bags.items()}
