"""Deterministic profiles and their evaluation at the wheels."""
import numpy as np
import pytest

from master.excitation.profiles import GridProfile, bump_profile, harmonic_profile, read_profile_csv


def test_evaluation_interpolates_each_rail_and_gives_speed_times_slope():
    rng = np.random.default_rng(0)
    n, dx, x0, v = 1000, 0.2, -10.0, 50.0
    tab = rng.standard_normal((4, n))
    p = GridProfile(x0, dx, *tab)
    x = np.concatenate([rng.uniform(-20.0, 200.0, 60), [x0, x0 + dx * (n - 1), x0 - 0.3 * dx,
                                                          x0 + dx * (n - 0.5)]])
    out = p.evaluate(x, v)
    # the reference: the table with one zero grid point added beyond each end
    xs = np.concatenate([[x0 - dx], p.x, [x0 + n * dx]])
    for k in range(64):
        rows = (0, 1) if k % 2 == 0 else (2, 3)    # even index = left wheel
        for r, row in enumerate(rows):
            t = np.concatenate([[0.0], tab[row], [0.0]])
            assert out[r, k] == pytest.approx(np.interp(x[k], xs, t, left=0, right=0), abs=1e-12), (k, r)
            i = int(np.floor((x[k] - x0) / dx)) + 1  # interval index in the padded table
            slope = v * (t[i + 1] - t[i]) / dx if 0 <= i < len(t) - 1 else 0.0
            assert out[2 + r, k] == pytest.approx(slope, rel=1e-9, abs=1e-12), (k, r)


def test_harmonic_profile_derivative_and_zero_outside():
    lam, a, v = 8.0, 1e-3, 40.0
    p = harmonic_profile(lam, a, 0.0, 80.0)
    x = np.array([2.0, 2.0, 30.1, 30.1, 100.0, 100.0])
    out = p.evaluate(x, v)
    k = 2 * np.pi / lam
    np.testing.assert_allclose(out[1, :4], a * np.sin(k * x[:4]), atol=a * 2e-4)
    np.testing.assert_allclose(out[3, :4], v * a * k * np.cos(k * x[:4]), atol=v * a * k * 2e-2)
    assert np.all(out[:, 4:] == 0.0) and np.all(out[0] == 0.0)


def test_bump_depth_and_file_round_trip(tmp_path):
    b = bump_profile(50.0, 4.0, 0.01)
    assert b.evaluate(np.array([50.0, 50.0]), 10.0)[1, 0] == pytest.approx(0.01, rel=1e-6)
    f = tmp_path / "p.csv"
    f.write_text("x,irr_y,irr_z\n0,0,0\n1,0.001,0.002\n2,0,0\n")
    p = read_profile_csv(f)
    assert p.evaluate(np.array([0.5, 0.5]), 1.0)[1, 1] == pytest.approx(0.001)
    f.write_text("x,irr_y,irr_z\n0,0,0\n1,0,0\n3,0,0\n")
    with pytest.raises(ValueError, match="uniformly spaced"):
        read_profile_csv(f)


def test_wheel_irregularity_blocks_equal_pointwise_evaluation():
    from master.excitation.profiles import WheelIrregularity
    rng = np.random.default_rng(3)
    p = GridProfile(-50.0, 0.2, *rng.standard_normal((4, 2000)))
    x0 = -np.repeat(np.arange(8) * 2.5, 2)
    w = WheelIrregularity(p, x0, 55.0, 1e-3, chunk=64)
    for n in (0, 1, 63, 64, 65, 500, 3000):
        np.testing.assert_allclose(w.at(n), p.evaluate(x0 + 55.0 * 1e-3 * n, 55.0), rtol=0, atol=1e-12)
