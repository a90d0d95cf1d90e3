"""The update kernels' float32 ``tanh`` (:func:`_update_kernel.tanh32_`): within 3e-7 of
``tanh`` everywhere, at most 1, odd to the bit, NaN kept."""

from __future__ import annotations

import numpy as np


def test_tanh32_is_tanh_to_3e_7() -> None:
    from modrobot.learning.mlsh._update_kernel import tanh32_

    x = np.concatenate(
        [
            np.linspace(-12.0, 12.0, 240_001),
            [0.0, 1e-30, -1e-30, 1e-7, 7.9, 8.0, 50.0, np.inf, -np.inf],
        ]
    ).astype(np.float32)
    y = x.copy()
    tanh32_(y)
    exact = np.tanh(x.astype(np.float64))
    assert np.max(np.abs(y - exact)) <= 3e-7
    assert np.max(np.abs(y)) <= 1.0
    grid = y[:240_001]
    np.testing.assert_array_equal(grid, -grid[::-1])  # odd, to the bit
    nan = np.array([np.nan], dtype=np.float32)
    tanh32_(nan)
    assert np.isnan(nan[0])
