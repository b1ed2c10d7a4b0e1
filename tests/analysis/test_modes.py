"""An ensemble's best split in two (granular.analysis.modes) on values whose groups are
known."""

import numpy as np
import pytest

from granular.analysis import modes


def test_split_finds_two_separated_groups():
    v = np.array([-1550.0, -1640.0, -1545.0, -1552.0, -1635.0, -1548.0, -1630.0, -1547.0])
    mode, gap = modes.split(v)
    np.testing.assert_array_equal(mode, (v < -1600).astype(float))
    # nearest values -1630 and -1552 (78 Pa) over the pooled deviation of the two groups
    within = np.sqrt((((v[v < -1600] + 1635) ** 2).sum()
                      + ((v[v > -1600] - v[v > -1600].mean()) ** 2).sum()) / 6)
    assert gap == pytest.approx(78 / within)
    assert modes.gap_p_value(gap, 8, draws=2000) < 1e-3
    assert modes.gap_p_value(1.0, 8, draws=2000) > 0.3


def test_split_of_too_few_values_is_undefined():
    mode, gap = modes.split([1.0, np.nan, 2.0])
    assert np.isnan(mode).all() and np.isnan(gap)
    assert np.isnan(modes.gap_p_value(gap, 2))
