import numpy as np

from sim_node.low_level import checkers


def test_in_container_needs_inside_walls_and_below_rim():
    c = (0.2, 0.1, 0.772)
    assert checkers.in_container((0.22, 0.08, 0.77), c, 0.065, 0.04)
    assert not checkers.in_container((0.28, 0.1, 0.77), c, 0.065, 0.04)     # beyond a wall
    assert not checkers.in_container((0.2, 0.1, 0.83), c, 0.065, 0.04)      # above the rim (held over it)


def test_stacked_needs_centring_and_contact():
    base = (0.3, 0.0, 0.772)
    assert checkers.stacked((0.305, 0.01, 0.812), 0.04, base, 0.04)
    assert not checkers.stacked((0.34, 0.0, 0.812), 0.04, base, 0.04)       # slid off-centre
    assert not checkers.stacked((0.3, 0.0, 0.86), 0.04, base, 0.04)         # hovering


def test_in_sorter_slot_is_the_compartment_under_the_opening():
    opening = (0.3, 0.1, 0.822)
    assert checkers.in_sorter_slot((0.31, 0.09, 0.772), opening, 0.0375, 0.752)
    assert not checkers.in_sorter_slot((0.31, 0.2, 0.772), opening, 0.0375, 0.752)   # next compartment
    assert not checkers.in_sorter_slot((0.3, 0.1, 0.85), opening, 0.0375, 0.752)     # still above the lid


def test_wiping_covers_cells_only_in_contact():
    coverage = np.zeros((3, 3), dtype=bool)
    area, size, top = (0.3, 0.0, 0.7525), 0.12, 0.752
    sponge = (0.08, 0.05, 0.03)
    checkers.update_coverage(coverage, area, size, (0.3, 0.0, 0.80), 0.0, sponge, top)   # lifted: nothing
    assert not coverage.any()
    for y in np.linspace(-0.05, 0.05, 11):
        checkers.update_coverage(coverage, area, size, (0.28, y, top + 0.015), 0.0, sponge, top)
    assert coverage[:2].all() and not coverage[2].any()
    assert not checkers.wiped(coverage, 0.75)
    for y in np.linspace(-0.05, 0.05, 11):
        checkers.update_coverage(coverage, area, size, (0.33, y, top + 0.015), 0.0, sponge, top)
    assert checkers.wiped(coverage, 0.75)
