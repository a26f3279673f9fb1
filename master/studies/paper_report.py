"""``ttbi paper-report``: our results beside the paper's (section 3), as markdown.

Reads what the paper scenarios left under the output root (default ``./out``):

* ``paper_3_1/npem/study.nc`` and ``paper_3_1/mcs/study.nc`` (``ttbi study
  scenarios/paper_3_1.toml [--method mcs]``): the §3.1 comparison of NPEM and MCS;
  with the stored MCS samples (also while the MCS still runs): the standard deviations
  compared three ways (peaks, at the NPEM's peak time, window RMS, bootstrap SEs) and the
  NPEM's own error measured with its surrogate as a control variate;
* ``paper_pga_speed/sweep-*/sweep.nc`` and ``paper_creep_speed/sweep-*/sweep.nc``
  (``ttbi sweep ...``): Figs. 9-11, and the paper's findings checked against ours.

Whatever is missing is listed with the command that makes it. The paper's numbers are
those of DESIGN.md §6 (the paper's §3.1 text); its figures give no readable values.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import xarray as xr
from scipy import stats
from master.errors import TtbiError
from master.uq.mcs import load_histories, npem_control_variate, peak_bootstrap
from master.uq.npem import max_response
from master.uq.study import convergence_plots

# the paper's §3.1 (DESIGN.md §6): span-3 mid-span vertical displacement, mm
PAPER_31 = {"peak mean (mm)": (1.2572, 1.2619), "peak std (mm)": (0.01387, 0.01415)}
PAPER_FINDINGS = (
    ("car_ay", "x_up", "pga", "lateral car-body acceleration grows with the PGA (§3.2)"),
    ("car_az", "flat", "pga", "vertical car-body acceleration is little affected by the PGA (§3.2)"),
    ("car_az", "curve_up", "pga", "vertical car-body acceleration grows with the speed (§3.4)"),
    ("mid_az", "curve_up", "pga", "mid-span vertical acceleration grows with the speed (§3.4)"),
    ("car_az", "x_up", "creep", "vertical car-body acceleration grows with the creep camber (§3.3)"),
    ("car_ay", "flat", "creep", "lateral car-body acceleration is little affected by the creep (§3.3)"),
)


def _load(path: Path):
    return xr.load_dataset(path) if path.is_file() else None


def _span3(ds, name, scale=1e3):
    s = min(3, ds.sizes["span"])
    return scale * float(ds[name].sel(span=s))


def _vehicle_label(ds) -> str:
    """The vehicle and wheel–rail contact a study or sweep was run with: the profile pair of
    the ``[ice3_3d]`` table of its recorded vehicle config (``configs`` attribute, the file's
    contents when the study ran), or the equivalent cone. Results recorded before configs
    were stored fall back to reading the config file now (said so in the label)."""
    try:
        veh = json.loads(ds.attrs["scenario"])["vehicle"]
    except (KeyError, TypeError, ValueError):
        return "vehicle: not recorded"
    kind, cfg = veh.get("vehicle_type", "?"), veh.get("config") or ""
    contact = ("equivalent cone (vehicle_fmu.contact.EquivalentGeometry defaults; results run before "
               "2026-12-15 have its Kalker coefficients 37 % low, README)")
    table, note = None, ""
    recorded = json.loads(ds.attrs.get("configs", "{}") or "{}")
    if "vehicle" in recorded:
        table = recorded["vehicle"].get("ice3_3d", {})
    elif cfg:
        import tomllib
        try:
            table = tomllib.loads(Path(cfg).read_text()).get("ice3_3d", {})
            note = " (config read at report time, not recorded with the results)"
        except (OSError, ValueError):
            contact = f"config {cfg} (not readable here)"
    if table and "wheel_profile" in table:
        contact = (f"{table['wheel_profile']} on {table.get('rail_profile', '?')}, "
                   f"{table.get('contact', 'elastic')} profile contact{note}")
    return f"vehicle {kind}, wheel–rail contact: {contact}"


def _code_label(ds) -> str:
    """"code <version> (N samples), ..." from the study's code_versions attribute."""
    try:
        counts = json.loads(ds.attrs["code_versions"])
    except (KeyError, TypeError, ValueError):
        return "code version not recorded"
    parts = [f"{v or 'not recorded'} ({n})" for v, n in counts.items()]
    return "code " + ", ".join(parts) if parts else "code version not recorded"


def section_31(root: Path) -> list[str]:
    npem, mcs = (_load(root / "paper_3_1" / m / "study.nc") for m in ("npem", "mcs"))
    out = ["## §3.1 NPEM against Monte Carlo (200 km/h, 8 mm creep, 0.2 g)", ""]
    if npem is None and mcs is None:
        return out + ["Not run yet: `ttbi study scenarios/paper_3_1.toml` (NPEM) and "
                      "`ttbi study scenarios/paper_3_1.toml --method mcs`.", ""]
    mcs_folder = root / "paper_3_1" / "mcs"
    hist = _stored_histories(mcs_folder, npem) if npem is not None else None
    controls = _control_variates(root / "paper_3_1" / "npem", mcs_folder, npem, hist) if hist else {}
    cv = _cv_peaks(controls, npem)
    out += ["Span-3 mid-span vertical displacement (the paper's Fig. 8 quantity). MCS_cv: the same "
            "stored MCS samples with the NPEM surrogate as a control variate (last table of this "
            "section); its ± is the standard error of that Monte Carlo estimate.", "",
            "| quantity | paper NPEM | paper MCS | paper NPEM/MCS − 1 | ours NPEM | ours MCS (± SE) "
            "| ours NPEM/MCS − 1 | ours MCS_cv (± SE) | ours NPEM/MCS_cv − 1 |",
            "|---|---|---|---|---|---|---|---|---|"]
    keys = {"peak mean (mm)": "peak_of_mean_mid_z", "peak std (mm)": "peak_of_std_mid_z"}
    verdict = []
    for label, (pn, pm) in PAPER_31.items():
        on = _span3(npem, keys[label]) if npem is not None else math.nan
        om = _span3(mcs, keys[label]) if mcs is not None else math.nan
        se = ""
        if mcs is not None:
            n = mcs.attrs["n_finished"]
            # SE of the peak of the mean: std / sqrt(N) at the peak; of the std: std / sqrt(2(N-1))
            sd = _span3(mcs, "peak_of_std_mid_z")
            se = f" ± {sd / math.sqrt(n if 'mean' in label else 2 * (n - 1)):.5f}"
        f = lambda v, s="": "not run" if math.isnan(v) else f"{v:.5f}{s}"  # noqa: E731
        rel = "—" if math.isnan(on) or math.isnan(om) else f"{100 * (on / om - 1):+.2f} %"
        oc, oc_se = cv.get(label, (math.nan, math.nan))
        rel_c = "—" if math.isnan(on) or math.isnan(oc) else f"{100 * (on / oc - 1):+.2g} %"
        out.append(f"| {label} | {pn} | {pm} | {100 * (pn / pm - 1):+.2f} % | {f(on)} | {f(om, se)} "
                   f"| {rel} | {f(oc, f' ± {oc_se:.2g}')} | {rel_c} |")
        tol = 0.005 if "mean" in label else 0.05
        for name, ref in (("MCS", om), ("MCS_cv", oc)):
            if not (math.isnan(on) or math.isnan(ref)):
                d = on / ref - 1
                verdict.append(f"{label.split(' (')[0]} vs {name} {100 * d:+.2g} % "
                               f"({'within' if abs(d) <= tol else 'outside'} {100 * tol:g} %)")
    out.append("")
    if verdict:
        out += ["- Issue 8's criteria (NPEM within 0.5 % of the MCS for the peak mean, within 5 % for "
                "the peak std): " + "; ".join(verdict) + (f"; MCS_cv from {cv['n']} samples" if cv else "")
                + "."]
    for name, ds in (("NPEM", npem), ("MCS", mcs)):
        if ds is None:
            continue
        reduced = "" if ds.attrs["dim"] == 130 else " (the paper: 130; fewer KLE terms keep only the long waves, so the spread is smaller)"
        out.append(f"- {name}: {ds.attrs['n_finished']} of {ds.attrs['n_points']} runs "
                   f"({ds.attrs['status']}), {ds.attrs['sum_sample_wall_s'] / 3600:.2f} h of crossings; "
                   f"{ds.attrs['dim']} random variables{reduced}; {_vehicle_label(ds)}; "
                   f"{_code_label(ds)}.")
    if mcs is not None and "peak_car_az_skewness" in mcs:
        sk = float(mcs["peak_car_az_skewness"].sel(car=1))
        sp = float(mcs["peak_car_az_shapiro_p"].sel(car=1))
        out.append(f"- Gaussian reading of μ ± 3σ: car-1 peak vertical acceleration skewness {sk:.2f}, "
                   f"Shapiro–Wilk p = {sp:.3g}.")
    if npem is not None and mcs is not None:
        for q in ("car_az", "car_ay"):
            a, b = (float(d[f"max_response_{q}"].sel(car=1)) for d in (npem, mcs))
            out.append(f"- car 1 {q} max |μ ± 3σ|: NPEM {a:.4f}, MCS {b:.4f} m/s² ({100 * (a / b - 1):+.1f} %).")
    out.append("")
    if npem is not None:
        out += std_comparison(mcs_folder, npem, histories=hist, controls=controls if hist else None)
    return out


def _stored_histories(mcs_folder: Path, npem: xr.Dataset) -> dict | None:
    """The :data:`STD_ROWS` histories of the MCS samples stored so far (one pass over the
    files, ``master.uq.mcs.load_histories``), or None without samples."""
    if not (mcs_folder / "study.json").is_file():
        return None
    try:
        return load_histories(mcs_folder, [(q, k) for q, _, k, *_ in _std_rows(npem)])
    except TtbiError:
        return None


def _cv_peaks(controls: dict, npem: xr.Dataset) -> dict:
    """{"peak mean (mm)": (value, SE), "peak std (mm)": (value, SE), "n": samples} of span-3
    mid-span displacement from the stored MCS samples with the NPEM surrogate as control
    variate (its row of :func:`_control_variates`); empty where that could not be formed."""
    k = min(3, npem.sizes["span"])
    if ("mid_z", k) not in controls:
        return {}
    c = controls[("mid_z", k)][1]
    jm, js = int(np.argmax(np.abs(c["mean_cv"]))), int(np.argmax(c["std_cv"]))
    return {"peak mean (mm)": (1e3 * abs(c["mean_cv"][jm]), 1e3 * c["mean_diff_se"][jm]),
            "peak std (mm)": (1e3 * c["std_cv"][js], 1e3 * c["std_cv_se"][js]), "n": c["n"]}


# (history, axis, component, label, unit scale, unit) of the NPEM/MCS standard-deviation table
STD_ROWS = (("mid_z", "span", 3, "mid-span displacement", 1e3, "mm"),
            ("mid_az", "span", 3, "mid-span vertical acceleration", 1.0, "m/s²"),
            ("car_az", "car", 1, "car-body vertical acceleration", 1.0, "m/s²"),
            ("car_ay", "car", 1, "car-body lateral acceleration", 1.0, "m/s²"))


def _std_rows(npem: xr.Dataset):
    """(quantity, axis, component, label, scale, unit) of the :data:`STD_ROWS` the NPEM study
    has, the component clipped to its axis (span 3 is the last span of a shorter bridge)."""
    for q, axis, k, what, scale, unit in STD_ROWS:
        if f"std_{q}" in npem:
            k = min(k, npem.sizes[axis])
            yield q, axis, k, f"{axis} {k} {what}", scale, unit


def std_comparison(mcs_folder: Path, npem: xr.Dataset, replicates: int = 200,
                   histories: dict | None = None, controls: dict | None = None) -> list[str]:
    """NPEM against the Monte Carlo samples stored so far, for the standard deviation, three
    ways (``master.uq.mcs.peak_bootstrap``): the peaks over time (the paper's reading, biased
    upward for the MCS by the maximum over a noisy history), the MCS std at the NPEM's peak
    time, and the RMS over the window where the NPEM std exceeds half its maximum. Also writes
    the convergence figures into the MCS folder. Empty without stored samples. ``histories``
    and ``controls``: those of :func:`_stored_histories` and :func:`_control_variates`, if
    already computed."""
    # every sample read once for all rows, the convergence plots and the cv table
    hist = histories if histories is not None else _stored_histories(mcs_folder, npem)
    if hist is None:
        return []
    rows = []
    for q, axis, k, label, scale, unit in _std_rows(npem):
        h = hist[(q, k)]
        ref = npem[f"std_{q}"].sel({axis: k}).values
        if ref.shape != h["x"].shape[1:]:
            continue
        rows.append((label, unit, scale, ref, peak_bootstrap(h["x"], ref, replicates)))
    if not rows:
        return []
    n = rows[0][4]["n"]
    figs = convergence_plots(mcs_folder, histories=hist)
    out = [f"Standard deviations, NPEM against the {n} Monte Carlo samples stored in "
           f"`{mcs_folder}` (± bootstrap standard errors, {replicates} resamplings of the crossings). "
           "The peak over time of an MCS std history is biased upward: the maximum picks the largest "
           "sampling error, most where the true std is flat (car-body accelerations); the bootstrap "
           "bias is a lower bound of it. The comparisons at the NPEM's peak time and as an RMS over "
           "its main window (std > half its maximum) avoid the maximum.", "",
           "| quantity | NPEM peak std | MCS peak std (bootstrap bias) | NPEM/MCS − 1 at the peaks "
           "| at the NPEM peak time | window RMS |", "|---|---|---|---|---|---|"]
    for label, unit, scale, ref, b in rows:
        pn = ref.max()
        j = b["ref_peak_time_index"]

        def rel(a, m, se):
            return f"{100 * (a / m - 1):+.1f} % ± {100 * a * se / m ** 2:.1f}"
        out.append(f"| {label} ({unit}) | {scale * pn:.5g} | {scale * b['peak_std']:.5g} ± "
                   f"{scale * b['peak_std_se']:.2g} ({scale * b['peak_std_bias']:+.2g}) | "
                   f"{rel(pn, b['peak_std'], b['peak_std_se'])} | "
                   f"{rel(ref[j], b['std_at_ref_peak'], b['std_at_ref_peak_se'])} | "
                   f"{rel(b['ref_window_rms'], b['window_rms'], b['window_rms_se'])} |")
    out += ["", "Convergence with N: " + ", ".join(f"`{f.name}`" for f in figs) + f" (in `{mcs_folder}`).", ""]
    out += control_variate_table(mcs_folder.parent / "npem", mcs_folder, npem, hist, controls)
    return out


def _control_variates(npem_folder: Path, mcs_folder: Path, npem: xr.Dataset,
                      histories: dict | None = None) -> dict:
    """{(quantity, component): (label, ``master.uq.mcs.npem_control_variate`` result)} for the
    rows of :data:`STD_ROWS` that the NPEM study (``npem``, its study.nc) has; rows that cannot
    be formed are left out, all of them without an NPEM study folder. ``histories``: those of
    :func:`_stored_histories`, if already read."""
    if not (npem_folder / "study.json").is_file():
        return {}
    out = {}
    for q, axis, k, label, _, _ in _std_rows(npem):
        try:
            out[(q, k)] = (label, npem_control_variate(npem_folder, mcs_folder, q, k,
                                                       history=(histories or {}).get((q, k))))
        except (TtbiError, KeyError, OSError):
            continue
    return out


def control_variate_table(npem_folder: Path, mcs_folder: Path, npem: xr.Dataset,
                          histories: dict | None = None, controls: dict | None = None) -> list[str]:
    """The NPEM's own error, measured on the MCS samples with its surrogate as a control
    variate, for the rows of :data:`STD_ROWS` that the NPEM study has (:func:`_control_variates`,
    or ``controls`` if already computed)."""
    if controls is None:
        controls = _control_variates(npem_folder, mcs_folder, npem, histories)
    rows = list(controls.values())
    if not rows:
        return []
    out = [f"The NPEM's own error, measured on the same {rows[0][1]['n']} MCS samples with the NPEM "
           "surrogate (h(0) + Σ_k [q_k(ξ_k) − h(0)], the quadratic through its three runs on each axis, "
           "whose mean and variance the NPEM is exactly) as a control variate: the MCS estimates "
           "μ_cv = μ_NPEM + mean(y − g), σ_cv² = σ_NPEM² + s²(y) − s²(g). Where the surrogate follows "
           "every sample (correlation ≈ 1) the NPEM error is known to a small fraction of the raw "
           "Monte Carlo standard error. The last column is the sampling error common to both "
           "estimates: the surrogate's own std over the same samples against the NPEM's exact one, "
           "at the NPEM's peak time.", "",
           "| quantity | corr(y, g) | peak mean: NPEM/MCS_cv − 1 | peak std: NPEM/MCS_cv − 1 "
           "| max \\|μ ± 3σ\\|: NPEM/MCS_cv − 1 | raw MCS std / NPEM − 1 | surrogate on the samples / NPEM − 1 "
           "| its probability |", "|---|---|---|---|---|---|---|---|"]
    for label, c in rows:
        jm = int(np.argmax(np.abs(c["mean_cv"])))
        pm_n, pm_c = np.max(np.abs(c["mean_npem"])), abs(c["mean_cv"][jm])
        js = int(np.argmax(c["std_cv"]))
        ps_n, ps_c = np.max(c["std_npem"]), c["std_cv"][js]
        jn = int(np.argmax(c["std_npem"]))
        sy = c["std_mcs"][jn]
        sg = math.sqrt(max(sy ** 2 - c["var_diff"][jn], 0.0))

        def rel(a, b, se):
            return f"{100 * (a / b - 1):+.2g} % ± {100 * a * se / b ** 2:.1g}"
        mean_txt = (rel(pm_n, pm_c, c["mean_diff_se"][jm]) if pm_c > 10 * c["mean_diff_se"][jm]
                    else "— (mean ≈ 0)")
        env_n = max_response(c["mean_npem"], c["std_npem"], axis=None)
        env_c = max_response(c["mean_cv"], c["std_cv"], axis=None)
        je = int(np.argmax(env_c))
        env_se = math.sqrt(c["mean_diff_se"][je] ** 2 + 9 * c["std_cv_se"][je] ** 2)
        # the surrogate's sample variance over N Gaussian samples: (N − 1) s²/σ² ~ χ²(N − 1)
        # where g is linear in ξ (the vertical responses); two-sided probability of a ratio as
        # far from 1 as this one
        n_s = c["n"]
        ratio = (sg / c["std_npem"][jn]) ** 2
        p_two = 2 * min(stats.chi2.sf(ratio * (n_s - 1), n_s - 1), stats.chi2.cdf(ratio * (n_s - 1), n_s - 1))
        out.append(f"| {label} | {c['corr']:.4f} | {mean_txt} | {rel(ps_n, ps_c, c['std_cv_se'][js])} | "
                   f"{rel(env_n.max(), env_c[je], env_se)} | "
                   f"{100 * (sy / c['std_npem'][jn] - 1):+.1f} % | {100 * (sg / c['std_npem'][jn] - 1):+.1f} % | "
                   f"{p_two:.2g} |")
    out += ["", "A small probability in the last column means the Monte Carlo samples themselves are "
            "unrepresentative along the direction the response is sensitive to (the sample variance of "
            "the NPEM surrogate, a fixed function of ξ, is χ²-distributed for a linear surrogate): the "
            "raw MCS moments then carry that sampling error, which the control-variate estimates remove.", ""]
    return out


FLOOR = 1e-6   # m/s²: below it a maximum is "no response" (round-off of a zero excitation)


def _ends(v: np.ndarray) -> tuple[float, float]:
    """First and last finite value (NaN, NaN if fewer than 2)."""
    v = v[np.isfinite(v)]
    return (float(v[0]), float(v[-1])) if len(v) >= 2 else (math.nan, math.nan)


def _describe(pairs) -> tuple[str, float]:
    """Median relative change over the (first, last) pairs, with a text; changes from
    no response are given as absolute values."""
    pairs = [(a, b) for a, b in pairs if np.isfinite(a)]
    if not pairs:
        return "no data", math.nan
    if all(max(abs(a), abs(b)) < FLOOR for a, b in pairs):
        return "no response at these points", 0.0
    if all(abs(a) < FLOOR for a, _ in pairs):
        last = np.median([b for _, b in pairs])
        return f"from no response to {last:.3g} m/s² (median over the curves)", math.inf * np.sign(last)
    t = float(np.median([(b - a) / abs(a) for a, b in pairs if abs(a) >= FLOOR]))
    return f"{100 * t:+.0f} % (median over the curves)", t


def section_sweep(root: Path, name: str, title: str, kind: str) -> list[str]:
    paths = sorted((root / name).glob("sweep-*/sweep.nc"))
    out = [f"## {title}", ""]
    if not paths:
        return out + [f"Not run yet: `ttbi sweep scenarios/{name}_sweep.toml` "
                      f"(`--statistic cv --set study.samples=10` for NPEM-quality maxima at a fraction "
                      f"of the cost, or `--statistic centre` for the deterministic screening).", ""]
    for path in paths:
        ds = xr.load_dataset(path)
        stat = ds.attrs["statistic"]
        out += [f"Statistic **{stat}** ({ds.attrs['definition']}); {ds.attrs['n_done']} of "
                f"{ds.attrs['n_points']} points; {_vehicle_label(ds)}; figure "
                f"`{path.parent / 'sweep.png'}`.", ""]
        xk, ck = ds.attrs["x_key"], ds.attrs["curve_key"]
        head = f"| {ck} | {xk} | car-body ay | car-body az | mid-span ay | mid-span az |"
        out += [head, "|---|---|---|---|---|---|"]
        for c, cv in enumerate(ds["curve"].values):
            for j, xv in enumerate(ds["x"].values):
                vals = " | ".join(f"{float(ds[f'max_{q}'].values[c, j]):.4f}"
                                  for q in ("car_ay", "car_az", "mid_ay", "mid_az"))
                out.append(f"| {cv:g} | {xv:g} | {vals} |")
        out.append("")
        if stat == "centre":
            out += ["(The centre statistic has no random track: the random part of the paper's "
                    "maxima is missing, so compare trends, not magnitudes.)", ""]
        elif stat == "cv":
            n = int(ds.attrs.get("samples_per_point", 0))
            rel = [float(ds[f"se_max_{q}"].values[c, j] / ds[f"max_{q}"].values[c, j])
                   for q in ("car_ay", "car_az", "mid_ay", "mid_az") for c in range(ds.sizes["curve"])
                   for j in range(ds.sizes["x"])
                   if f"se_max_{q}" in ds and ds[f"max_{q}"].values[c, j] > FLOOR]
            rel = [r for r in rel if np.isfinite(r)]
            span = f"{100 * min(rel):.2g}–{100 * max(rel):.2g} %" if rel else "—"
            out += [f"({n} Monte Carlo samples per point with the surrogate of each curve's "
                    f"{ds.attrs.get('control', '')} control study as control variate; standard errors of "
                    f"the maxima {span} of the value, "
                    f"se_max_* in sweep.nc, drawn as ± 2 SE bars.)", ""]
        elif stat == "mcs":
            n = int(ds.attrs.get("samples_per_point", 0))
            out += [f"({n} Monte Carlo samples per point: the standard error of each max |μ ± 3σ| is "
                    f"about σ·sqrt(1/N + 9/(2(N-1))) = {math.sqrt(1 / n + 4.5 / max(n - 1, 1)):.2f} σ, "
                    f"σ the point's standard deviation (peak_std_* in sweep.nc).)" if n > 1 else
                    "(Monte Carlo statistic.)", ""]
        out += ["The paper's findings, checked on these points (relative change over the "
                "range; 'flat' means below 20 %):", ""]
        for q, how, k, text in PAPER_FINDINGS:
            if k != kind:
                continue
            v = ds[f"max_{q}"].values
            if how == "curve_up":
                if v.shape[0] < 2:
                    continue
                desc, t = _describe([_ends(v[:, j]) for j in range(v.shape[1])])
                ok = t > 0
            else:
                desc, t = _describe([_ends(v[c]) for c in range(v.shape[0])])
                ok = t > 0 if how == "x_up" else abs(t) < 0.2
            out.append(f"- {text}: ours {desc} — {'agrees' if ok else 'does not agree'}.")
        lim = json.loads(ds.attrs["limits"])
        for q in ("car_ay", "car_az", "mid_az"):
            over = [(float(ds['curve'].values[c]), float(ds['x'].values[j]))
                    for c in range(ds.sizes["curve"]) for j in range(ds.sizes["x"])
                    if ds[f"max_{q}"].values[c, j] > lim[q][0]]
            out.append(f"- {q} above {lim[q][0]} m/s² ({lim[q][1]}): "
                       + (", ".join(f"({a:g}, {b:g})" for a, b in over) if over else "none") + ".")
        out.append("")
    return out


def write_report(root: str | Path | None = None, out: str | Path | None = None) -> Path:
    root = Path(root) if root else Path.cwd() / "out"
    path = Path(out) if out else root / "paper_report.md"
    lines = ["# ttbi against the paper (section 3)", "",
             "Generated by `ttbi paper-report` from the studies under "
             f"`{root}`. Paper numbers: §3.1 text (DESIGN.md §6); its Figs. 9–11 give trends, "
             "not readable values, so its findings are checked as statements.", ""]
    lines += section_31(root)
    lines += section_sweep(root, "paper_pga_speed", "Figs. 9 and 11: PGA and speed", "pga")
    lines += section_sweep(root, "paper_creep_speed", "Fig. 10: creep camber and speed", "creep")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path
