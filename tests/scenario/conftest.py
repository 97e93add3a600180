"""Shared scenario files for the main-job tests."""

import pytest

#: A goal inside a closed cage of six boxes: valid input, but unreachable.
ENCLOSED_GOAL_TOML = """
[world]
bounds = [0, 10, 0, 10, 0, 3]
boxes = [[4, 6, 4, 6, 0, 0.5], [4, 6, 4, 6, 2.5, 3], [4, 4.5, 4, 6, 0, 3], [5.5, 6, 4, 6, 0, 3],
         [4, 6, 4, 4.5, 0, 3], [4, 6, 5.5, 6, 0, 3]]
[vehicle]
preset = "crazyflie"
radius = 0.1
[mission]
start = [1.0, 1.0, 1.0]
goal = [5.0, 5.0, 1.5]
[planner]
resolution = 0.1
"""


@pytest.fixture
def enclosed_goal_toml():
    """The TOML text of a scenario whose goal is unreachable."""
    return ENCLOSED_GOAL_TOML
