"""The truth invariants of the field (trials/footprint.py): each fails when it should."""
import math

from missionbot.config.robot import load_robot
from missionbot.config.mission import load_mission
from missionbot.trials.footprint import FootprintChecker

FIELD = "missions/field.yaml"


def checker():
    return FootprintChecker.of(load_mission(FIELD), load_robot())


def test_a_truth_inside_the_field_off_everything_holds():
    c = checker()
    c.check(0.0, 2.0, 0.0, 0.0)
    assert c.counts == {} and c.violations() == []


def test_a_truth_forced_outside_the_boundary_is_a_boundary_violation():
    c = checker()
    c.check(0.0, -2.8, 0.0, 0.0)  # the axle inside, the rear 0.6 m over the edge at x = -3
    c.check(0.05, -2.8, 0.0, 0.0)  # the same excursion: one episode
    assert c.counts == {"boundary": 1}
    assert "left the boundary" in c.violations()[0]
    c.check(0.1, 2.0, 0.0, 0.0)
    c.check(0.15, 23.5, 8.0, 0.0)  # a second excursion
    assert c.counts == {"boundary": 2}


def test_a_footprint_over_a_keep_out_is_a_keep_out_violation():
    c = checker()
    c.check(0.0, 5.5, 5.5, 0.0)  # the front (0.9 m) over the weather station at x >= 6
    assert c.counts == {"keep_out": 1}
    assert "keep_out[0]" in c.violations()[0]


def test_a_wheel_in_another_plots_disc_tramples_it_but_not_the_target():
    c = checker()
    # plot-c is at (0, 17.5); the left wheel 0.6 m left of the axle: axle at (0.3, 16.9) facing east
    c.check(0.0, 0.3, 16.9, 0.0, allowed=frozenset({"plot-c"}))
    assert c.counts == {}
    c.check(0.1, 0.3, 16.9, 0.0)
    assert c.counts == {"plot_trampled": 1} and "plot plot-c" in c.violations()[0]
    # the body over the plot with the wheels clear of its disc is no trampling
    c2 = checker()
    c2.check(0.0, 0.0, 17.5, math.pi / 2, allowed=frozenset())
    assert "plot_trampled" not in c2.counts


def test_a_wheel_beyond_an_outline_that_does_not_cover_it_still_tramples_a_plot():
    """A diamond outline narrower at the axle than the wheels' patches: the wheels reach further
    from the axle than the outline's circumradius, and the truth check judges the wheels."""
    import dataclasses

    from missionbot.planning.footprint import Footprint

    base = load_robot()
    g = base.geometry
    half = g.wheel_separation_m / 2.0
    diamond = [[0.5, 0.0], [0.0, half], [-0.5, 0.0], [0.0, -half]]
    robot = dataclasses.replace(base, geometry=dataclasses.replace(g, length_m=None, front_m=None, rear_m=None,
                                                                   width_m=None, outline_m=diamond))
    fp = Footprint.of(robot)
    clearance = 0.5
    y = half + g.wheel_width_m / 2.0 + clearance - 0.05  # the wheel's outer edge 0.45 m from the plot
    assert y > clearance + fp.circumradius  # beyond what the outline alone would reach
    truth = FootprintChecker(fp, None, [], [("p", 0.0, y)], clearance)
    truth.check(0.0, 0.0, 0.0, 0.0)
    assert truth.counts == {"plot_trampled": 1}, truth.violations()
