"""``ttbi irregularity``: a sample of the scenario's random track, the Welch PSD of samples
against the target spectrum, the KLE eigenvalues and the variance captured per wavelength band."""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from master.excitation.irregularity import random_track_profile
from master.excitation.kle import band_report, kle_from_spectrum
from master.excitation.random_track import Band, generate_samples, welch_psd
from master.excitation.spectra import get_spectrum
from master.scenario.spec import Scenario

log = logging.getLogger(__name__)


def irregularity_report(scn: Scenario, out_dir: str | Path, n_samples: int = 200,
                        n_terms: int = 130) -> list[Path]:
    """Plots and tables of the scenario's random track: one sample (both rails), the
    Welch PSD of ``n_samples`` samples against the target, the KLE eigenvalues and the
    captured-variance curve (analytic covariance, paper's 1000 m record at the
    scenario's dx), and the variance captured per wavelength band (CSV)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt


    s = scn.irregularity
    if s.type != "random":
        raise ValueError(f"{scn.path}: [irregularity] type is {s.type!r}; the report needs 'random'")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    band = Band(s.lambda_min, s.lambda_max)
    files = []

    prof = random_track_profile(scn)
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for ax, (name, l, r) in zip(axes, (("vertical z", prof.z_left, prof.z_right),
                                       ("alignment y", prof.y_left, prof.y_right))):
        ax.plot(prof.x, 1e3 * l, lw=0.6, label="left rail")
        ax.plot(prof.x, 1e3 * r, lw=0.6, ls="--", label="right rail")
        ax.set_ylabel(f"{name} (mm)")
        ax.grid(alpha=0.3)
        for xb in (scn.bridge.bridge_start, scn.bridge.bridge_end):
            ax.axvline(xb, color="k", lw=0.8)
    axes[0].legend(fontsize=8)
    axes[1].set_xlabel("x (m)")
    fig.suptitle(f"{s.spectrum}, seed {s.seed}, λ {s.lambda_min:.2f}–{s.lambda_max:.0f} m", fontsize=9)
    fig.tight_layout()
    files.append(out / "irregularity_sample.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)

    rows = ["component,band_m,target_variance_m2,kle_variance_m2,captured_fraction"]
    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(15, 4.5))
    rng = np.random.default_rng(s.seed)
    for comp in s.components:
        sp = get_spectrum(s.spectrum, comp)
        _, samples = generate_samples(sp, rng, n_samples, length=1000.0, dx=s.dx, band=band,
                                      method=s.method)
        om, S = welch_psd(samples, s.dx, nperseg=2048)
        keep = (om >= band.omega_lo) & (om <= band.omega_hi)
        ax1.loglog(om[keep], S[keep], lw=0.8, label=f"{comp}: {n_samples} samples")
        ax1.loglog(om[keep], sp.psd(om[keep]), "k--", lw=0.8)
        kle = kle_from_spectrum(sp, length=1000.0, dx=s.dx, band=band, n_terms=n_terms)
        ax2.semilogy(np.arange(1, kle.n_terms + 1), kle.eigenvalues, lw=1, label=comp)
        ax3.plot(np.arange(1, kle.n_terms + 1), 100 * kle.cumulative_fraction(), lw=1, label=comp)
        bands = [(2.0, 10.0), (10.0, 15.0), (15.0, 20.0), (20.0, 50.0), (50.0, 100.0), (100.0, 1000.0)]
        for rep in band_report(kle, bands, sp, (band.omega_lo, band.omega_hi)):
            rows.append(f"{comp},{rep['lam_lo']:g}-{rep['lam_hi']:g},{rep['target']:.6g},"
                        f"{rep['captured']:.6g},{rep['fraction']:.4f}")
        log.info(f"{comp}: {kle.n_terms} KLE terms capture {100 * kle.captured_fraction():.2f} % of the variance")
    ax1.set_xlabel("Ω (rad/m)")
    ax1.set_ylabel("one-sided PSD (m²/(rad/m))")
    ax1.set_title("Welch PSD of samples (dashed: target)", fontsize=9)
    ax2.set_xlabel("KLE term")
    ax2.set_ylabel("eigenvalue (m³)")
    ax3.set_xlabel("KLE terms")
    ax3.set_ylabel("captured variance (%)")
    for ax in (ax1, ax2, ax3):
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.tight_layout()
    files.append(out / "irregularity_psd_kle.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    files.append(out / "kle_band_report.csv")
    files[-1].write_text("\n".join(rows) + "\n")
    return files
