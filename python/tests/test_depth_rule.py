"""Protocol v4, part 3d's depth rule (python/benchmarks/protocol_v4_depth.py) on synthetic headrooms."""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "benchmarks"))
from protocol_v4_depth import choose, depth_index  # noqa: E402


def test_largest_headroom_at_or_above_the_threshold_is_chosen():
    assert choose({0: 0.10, 1: 0.30, 2: 0.45, 3: 0.05}) == 2
    assert choose({0: 0.25, 1: 0.24}) == 0


def test_nothing_below_the_threshold_is_chosen():
    assert choose({0: 0.249, 1: -0.5, 2: 0.0, 3: 0.2}) is None


def test_ties_go_to_the_shallower_depth():
    assert choose({0: 0.1, 1: 0.4, 2: 0.4, 3: 0.4}) == 1


def test_only_pocket_v2_maps_have_a_depth():
    assert [depth_index(f"pocket_v2_{k}") for k in (0, 2, 3, 8, 11)] == [0, 0, 1, 2, 3]
    assert depth_index("pocket_v2_12") is None
    assert depth_index("pocket_v1_0") is None
    assert depth_index("t_map_2_v2") is None
