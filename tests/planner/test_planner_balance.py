"""The lever-arm term on synthetic clouds whose answer is known: bars lying on a table."""

import numpy as np
import pytest

from services.planner.balance import cloud_segments, gravity_lever_arms


def bar_cloud(centre_x: float, length: float = 0.20, y: float = 0.0) -> np.ndarray:
    """The top and sides of a 3 x 3 cm bar along x, as a sensor above would see them."""
    xs = np.arange(-length / 2, length / 2 + 1e-9, 0.003) + centre_x
    ys = np.arange(-0.015, 0.0151, 0.003) + y
    zs = np.arange(0.0, 0.0301, 0.003)
    top = np.array([(x, yy, 0.03) for x in xs for yy in ys])
    sides = np.array([(x, y + s, z) for x in xs for s in (-0.015, 0.015) for z in zs])
    return np.vstack([top, sides])


CLOSING_Y = np.array([[0.0, 1.0, 0.0]])


def test_a_bar_gripped_at_its_middle_has_no_lever_arm_and_off_centre_grows_with_distance():
    cloud = bar_cloud(0.0)
    at = [0.0, 0.03, 0.06, 0.09]
    centres = np.array([[x, 0.0, 0.015] for x in at])
    levers = gravity_lever_arms(centres, np.repeat(CLOSING_Y, len(at), 0), cloud)
    assert levers[0] == pytest.approx(0.0, abs=0.002)
    assert np.all(np.diff(levers) > 0.01)
    # The segment is cut to a 10 cm ball: gripped 9 cm out, the part within reach has its
    # centroid at (-0.01 + 0.10) / 2, 4.5 cm from the grasp.
    assert levers[3] == pytest.approx(0.045, abs=0.005)


def test_a_neighbour_that_does_not_touch_is_another_segment_and_does_not_count():
    alone = bar_cloud(0.05)
    beside = np.vstack([alone, bar_cloud(0.05, y=0.05)])  # a second bar, 2 cm apart
    centres = np.array([[0.0, 0.0, 0.015]])
    a = gravity_lever_arms(centres, CLOSING_Y, alone)
    b = gravity_lever_arms(centres, CLOSING_Y, beside)
    assert a[0] == pytest.approx(b[0], abs=1e-9) and a[0] > 0.02
    _, labels = cloud_segments(beside, 0.01)
    assert len(np.unique(labels)) == 2


def test_the_lever_is_about_the_closing_axis_only():
    cloud = bar_cloud(0.0)
    centre = np.array([[0.06, 0.0, 0.015]])
    # Closing along the bar: its weight hangs between the pads, no torque about their axis.
    along = gravity_lever_arms(centre, np.array([[1.0, 0.0, 0.0]]), cloud)
    # Closing vertically: gravity is parallel to the axis, no torque about it either.
    vertical = gravity_lever_arms(centre, np.array([[0.0, 0.0, 1.0]]), cloud)
    across = gravity_lever_arms(centre, CLOSING_Y, cloud)
    assert along[0] == pytest.approx(0.0, abs=0.002)
    assert vertical[0] == pytest.approx(0.0, abs=1e-9)
    assert across[0] > 0.03


def test_no_cloud_near_a_grasp_gives_zero():
    far = np.array([[1.0, 1.0, 1.0]])
    assert gravity_lever_arms(far, CLOSING_Y, bar_cloud(0.0))[0] == 0.0
    assert gravity_lever_arms(far, CLOSING_Y, np.zeros((0, 3)))[0] == 0.0
    assert gravity_lever_arms(np.zeros((0, 3)), np.zeros((0, 3)), bar_cloud(0.0)).shape == (0,)
