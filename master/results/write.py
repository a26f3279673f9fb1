"""Writing a crossing's results: ``results.nc``, ``peaks.csv`` and the plots.

Every file appears whole or not at all: each is written under a temporary name in the same
folder (plots: in a temporary subfolder) and moved into place by ``os.replace``, so a reader
(or an interrupted run) never sees a half-written file.
"""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from master.results.dataset import Result, peaks_table
from master.results.plots import plot_all
from master.results.safety import plot_safety
from master.scenario.spec import Scenario


def status_line(ds) -> str:
    """The first line of peaks.csv: ``# status: <the run's status>`` on one line."""
    status = " | ".join(str(ds.attrs.get("status", "")).splitlines())
    return f"# status: {status}\n"


def _atomic_text(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _atomic_netcdf(ds, path: Path) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".tmp.nc", dir=path.parent)
    os.close(fd)
    try:
        ds.to_netcdf(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _atomic_plots(ds, out: Path) -> list[Path]:
    tmp = Path(tempfile.mkdtemp(prefix=".plots.", dir=out))
    try:
        made = plot_all(ds, tmp)
        if "qp" in ds:
            made.append(plot_safety(ds, tmp))
        files = []
        for p in made:
            os.replace(p, out / p.name)
            files.append(out / p.name)
        return files
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def write_results(result: Result, out_dir: str | Path, plots: bool = True) -> list[Path]:
    """Write results.nc, peaks.csv (first line ``# status: ...``, then
    ``quantity,where,value,unit`` rows) and the PNG plots into ``out_dir``; returns the files."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ds = result.dataset
    files = [out / "results.nc"]
    _atomic_netcdf(ds, files[0])
    if "time" in ds.dims:
        rows = [status_line(ds), "quantity,where,value,unit\n"]
        rows += [f"{q},{w},{v:.9g},{u}\n" for q, w, v, u in peaks_table(ds)]
        p = out / "peaks.csv"
        _atomic_text(p, "".join(rows))
        files.append(p)
        if plots:
            files += _atomic_plots(ds, out)
    return files


def default_out_dir(scn: Scenario) -> Path:
    return Path.cwd() / "out" / scn.run.name
