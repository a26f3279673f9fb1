"""Two `ttbi run` started together into one --out folder, N trials (issue 18): in each, one
run must be refused naming the holder and the other's results must be readable.

    python tests/study_concurrent_runs.py [N]      (default 20; about 10 s a trial on 2 cores)

Prints one line per trial and the count; exit status 1 if any trial broke the rule.
"""
from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import xarray as xr

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ('[run]\nname = "concurrent"\nfree_vibration = 0.2\n[vehicle]\nvehicle_type = "sprung_mass"\n'
            'n_cars = 1\n[bridge]\nn_spans = 1\n')


def trial(folder: Path) -> tuple[bool, str]:
    scn = folder / "s.toml"
    scn.write_text(SCENARIO)
    out = folder / "out"
    cmd = [sys.executable, "-m", "master.cli", "run", str(scn), "--out", str(out), "--quiet", "--no-plots"]
    procs = [subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    res = [(p.wait(timeout=600), p.communicate()[1]) for p in procs]
    codes = sorted(c for c, _ in res)
    refused = [e for c, e in res if c == 2]
    ok = codes == [0, 2] and len(refused) == 1 and "is in use by another run (pid" in refused[0]
    try:
        readable = xr.load_dataset(out / "results.nc").attrs["status"] == "ok"
    except Exception as exc:  # noqa: BLE001 - a broken file is the failure this script looks for
        readable, refused = False, [f"results.nc unreadable: {exc}"]
    return ok and readable, f"exit codes {codes}; " + (refused[0].strip().splitlines()[0] if refused else "")


def main(n: int = 20) -> int:
    good = 0
    for k in range(n):
        with tempfile.TemporaryDirectory() as d:
            ok, what = trial(Path(d))
        good += ok
        print(f"trial {k + 1}: {'ok' if ok else 'BROKEN'}: {what}", flush=True)
    print(f"{good} of {n} trials: one run refused, the other's results readable")
    return 0 if good == n else 1


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1]) if len(sys.argv) > 1 else 20))
