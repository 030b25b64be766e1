import pytest

from era_ros.contract.messages import ObjectState
from era_ros.agent_framework.visual_description import (COLOR_RGB, classify_color, describe, description_match_ratio,
                                                        left_to_right, parse_visual_description)


def obj(type_, color, y, grid):
    return ObjectState(name=f"{type_}_{y}", type=type_, color=color, position=(0.1, y, 0.77), grid=grid)


def test_classify_color_picks_the_nearest_canonical_colour():
    for name, rgb in COLOR_RGB.items():
        assert classify_color(rgb) == name
    assert classify_color((0.95, 0.05, 0.05)) == "red"
    assert classify_color((0.1, 0.45, 0.55)) == "teal"
    assert classify_color(None) == "unknown"


def test_describe_follows_the_seed_sentence():
    objects = [obj("star", "red", -0.35, (35, 15, 17)), obj("cube", "teal", -0.32, (57, 18, 18)),
               obj("container", "purple", -0.13, (49, 37, 17)), obj("cylinder", "azure", 0.31, (54, 81, 18))]
    assert describe(objects) == ("From left to right, I can see a red star at [35, 15, 17], a teal cube at "
                                 "[57, 18, 18], a purple container at [49, 37, 17], and an azure cylinder at "
                                 "[54, 81, 18].")


def test_describe_short_lists_and_exception_names():
    one = [obj("sponge", "yellow", 0.0, (1, 2, 3))]
    assert describe(one) == "From left to right, I can see a yellow sponge at [1, 2, 3]."
    two = one + [obj("shape sorter", "olive", 0.1, (4, 5, 6))]
    assert describe(two).endswith("a yellow sponge at [1, 2, 3] and an olive shape sorter at [4, 5, 6].")


def test_left_to_right_is_y_ascending():
    a, b, c = obj("cube", "red", 0.2, (0, 70, 0)), obj("star", "blue", -0.2, (0, 30, 0)), obj("moon", "gray", 0.0, (0, 50, 0))
    assert [o.type for o in left_to_right([a, b, c])] == ["star", "moon", "cube"]


def test_visual_description_parsing_of_the_papers_example():
    text = ("From left to right, I can see a red star at [35, 15, 17], a teal cube at [57, 18, 18], a purple "
            "container at [49, 37, 17], a red container at [76, 69, 17], and an orange cylinder at [54, 81, 18].")
    # "orange" is outside the colour space: kept as an unknown colour so the list stays aligned.
    assert parse_visual_description(text) == [("star", "red"), ("cube", "teal"), ("container", "purple"),
                                              ("container", "red"), ("orange cylinder", "")]


@pytest.mark.parametrize("text, expected", [
    ("A Red Star; then a TEAL cube.", [("star", "red"), ("cube", "teal")]),
    ("I see a blue shape sorter next to a lime moon", [("shape sorter", "blue"), ("moon", "lime")]),
    ("The image is blurry.", []),
    ("", []),
])
def test_visual_description_parsing_of_free_text(text, expected):
    assert parse_visual_description(text) == expected


def test_match_ratio_is_positional_over_the_ground_truth():
    objects = [ObjectState("s", "star", "red"), ObjectState("c", "Shape_Sorter", "blue")]
    assert description_match_ratio("a red star and a blue shape sorter", objects) == 1.0
    assert description_match_ratio("a blue shape sorter and a red star", objects) == 0.0
    assert description_match_ratio("a red star", objects) == 0.5
    assert description_match_ratio("a red star, a blue shape sorter, a green cube", objects) == 1.0
