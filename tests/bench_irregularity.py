"""Benchmarks for random track irregularity (issue 6). A script, not collected by pytest.

    python tests/bench_irregularity.py            # default sizes (paper: 5000 × 5000)

Prints: time for 5000 samples of 5000 points (FFT/chirp-z spectral representation,
target ≤ 10 s), the trigonometric series for comparison, the analytic-covariance KLE of
5000 points with 130 terms (target ≤ 30 s), the sample-covariance KLE of those 5000
samples (paper's Eqs. 26–28), and the peak memory (tracemalloc for numpy buffers and
the process's max RSS, target ≤ 2 GB).
"""
from __future__ import annotations

import argparse
import math
import resource
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from master.excitation.kle import kle_from_samples, kle_from_spectrum  # noqa: E402
from master.excitation.random_track import Band, FrequencyGrid, fft_samples, series_samples  # noqa: E402
from master.excitation.spectra import get_spectrum  # noqa: E402


def timed(label, fun, target=None):
    t0 = time.perf_counter()
    out = fun()
    dt = time.perf_counter() - t0
    verdict = "" if target is None else ("  OK" if dt <= target else "  OVER TARGET")
    tgt = "" if target is None else f" (target ≤ {target:g} s)"
    print(f"{label:<58s} {dt:8.2f} s{tgt}{verdict}")
    return out, dt


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=5000)
    ap.add_argument("--points", type=int, default=5000)
    ap.add_argument("--dx", type=float, default=0.2)
    ap.add_argument("--series", action="store_true", help="also time the series method")
    args = ap.parse_args(argv)

    s = get_spectrum("german_low", "vertical")
    length = (args.points - 1) * args.dx
    band = Band(2 * math.pi / 3, length)
    grid = FrequencyGrid.for_record(band, length)
    print(f"German low vertical, band λ ∈ [{band.lam_min:.3f}, {band.lam_max:.1f}] m, "
          f"{grid.n} mid-point frequencies (ΔΩ = {grid.d_omega:.3e} rad/m)")
    tracemalloc.start()

    rng = np.random.default_rng(2026)
    r, _ = timed(f"{args.samples} samples × {args.points} points, FFT (chirp-z)",
                 lambda: fft_samples(s, grid, args.points, args.dx, rng, args.samples), 10.0)
    if args.series:
        rng2 = np.random.default_rng(2026)
        x = args.dx * np.arange(args.points)
        r2, _ = timed(f"{args.samples} samples × {args.points} points, series (GEMM)",
                      lambda: series_samples(s, grid, x, rng2, args.samples))
        print(f"  max |FFT − series| / std = {np.max(np.abs(r - r2)) / r.std():.2e}")
        del r2
    var = r.var()
    print(f"  sample variance {var:.5e} m² vs band closed form "
          f"{s.variance(band.omega_lo, band.omega_hi):.5e} m²")

    ka, _ = timed(f"analytic-covariance KLE, {args.points} points, 130 terms",
                  lambda: kle_from_spectrum(s, length=length, dx=args.dx, band=band,
                                            n_terms=130), 30.0)
    print(f"  captured variance of 130 terms: {ka.captured_fraction():.4f}")
    ks, _ = timed(f"sample-covariance KLE, {args.samples}×{args.points}, 130 terms",
                  lambda: kle_from_samples(r, args.dx, n_terms=130))
    rel = ks.eigenvalues[:10] / ka.eigenvalues[:10] - 1
    print(f"  leading 10 eigenvalues, sample/analytic − 1: max |.| = {np.max(np.abs(rel)):.4f}")
    _, _ = timed("KLE samples from ξ, 5000 × 130 → 5000 × 5000",
                 lambda: ka.sample(np.random.default_rng(1), args.samples))

    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # kB → MB on Linux
    print(f"peak traced numpy/python memory {peak / 2**20:8.1f} MB; max RSS {rss:8.1f} MB "
          f"(target ≤ 2048 MB){'  OK' if rss <= 2048 else '  OVER TARGET'}")


if __name__ == "__main__":
    main()
