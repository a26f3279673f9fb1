"""Writing a crossing's results: ``results.nc``, ``peaks.csv`` and the plots."""
from __future__ import annotations

from pathlib import Path

from master.results.dataset import Result, peaks_table
from master.results.plots import plot_all
from master.results.safety import plot_safety
from master.scenario.spec import Scenario


def write_results(result: Result, out_dir: str | Path, plots: bool = True) -> list[Path]:
    """Write results.nc, peaks.csv and the PNG plots into ``out_dir``; returns the files."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ds = result.dataset
    files = [out / "results.nc"]
    ds.to_netcdf(files[0])
    if "time" in ds.dims:
        p = out / "peaks.csv"
        with p.open("w") as f:
            f.write("quantity,where,value,unit\n")
            for q, w, v, u in peaks_table(ds):
                f.write(f"{q},{w},{v:.9g},{u}\n")
        files.append(p)
        if plots:
            files += plot_all(ds, out)
            if "qp" in ds:
                files.append(plot_safety(ds, out))
    return files


def default_out_dir(scn: Scenario) -> Path:
    return Path.cwd() / "out" / scn.run.name
