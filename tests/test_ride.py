"""Sperling's ride index against its single-frequency closed form."""
import numpy as np
import pytest

from master.results.ride import sperling_index, sperling_weight


@pytest.mark.parametrize("direction", ["vertical", "lateral"])
@pytest.mark.parametrize("f,A", [(1.0, 0.3), (3.05, 0.5), (10.0, 1.0), (25.0, 0.2)])
def test_pure_tone(direction, f, A):
    dt = 2e-3
    t = np.arange(0, 20, dt)
    W = sperling_index(A * np.sin(2 * np.pi * f * t), dt, direction)
    exact = 0.896 * ((100 * A) ** 3 * sperling_weight(f, direction) / f) ** 0.1
    # bin-centred tones are exact; 3.05 Hz falls between bins (scalloping, ≤ 1.6 % of W)
    assert W == pytest.approx(exact, rel=2e-2), (W, exact)


def test_weighting_pieces_meet_at_their_breaks():
    """The standard's pieces meet within 5 % (vertical 1.6 % at 5.9 Hz, lateral 4.5 % at
    5.4 Hz): a check on the constants as typed."""
    for direction, breaks in (("vertical", (5.9, 20.0)), ("lateral", (5.4, 26.0))):
        for fb in breaks:
            lo, hi = sperling_weight([fb - 1e-6, fb + 1e-6], direction)
            assert lo == pytest.approx(hi, rel=5e-2), (direction, fb, lo, hi)
