"""Study (not a test): what the short waves do that 130 KLE terms drop (issue 6).

For a few seeds, the quick-start crossing (8-car ICE-3 as sprung masses, 200 km/h, bare
5-span bridge) on three random tracks of the German low-interference spectrum
(vertical profile and alignment, λ 2.09–1000 m):
  series  one random-phase sample of the whole band (the reference physics),
  kle     130 KLE terms per component (the paper's model),
  kle+sw  130 KLE terms above 15 m plus independent Gaussian series below 15 m.
Prints mean and spread over seeds of the peak car-body vertical acceleration, the peak
dynamic wheel load and the peak span-3 mid-span acceleration.

    OPENBLAS_NUM_THREADS=1 python tests/study_short_waves.py [--seeds 4]
"""
from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from master.crossing import run
from master.scenario.load import load_scenario
from master.paths import ROOT
from master.scenario.spec import IrregularitySpec


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=4)
    args = ap.parse_args()
    base = load_scenario(ROOT / "scenarios" / "quickstart.toml")
    base = replace(base, run=replace(base.run, free_vibration=0.3))
    cases = {"series": dict(type="random", method="series"),
             "kle": dict(type="kle", n_terms=130),
             "kle+sw": dict(type="kle", n_terms=130, lambda_split=15.0)}
    res = {k: [] for k in cases}
    for seed in range(1, args.seeds + 1):
        for name, kw in cases.items():
            scn = replace(base, irregularity=IrregularitySpec(seed=seed, **kw))
            ds = run(scn, progress=False).dataset
            static = float(ds["wheel_Q"].values[0].mean())
            res[name].append((float(ds["peak_car_az"].max()),
                              float((ds["wheel_Q_max"] - ds["wheel_Q_min"]).max()) / 2 / static,
                              float(ds["peak_mid_az"].values[2])))
            print(f"seed {seed} {name:7s} car az {res[name][-1][0]:.4f} m/s2, dQ/Q {res[name][-1][1]:.4f}, "
                  f"span-3 az {res[name][-1][2]:.4f} m/s2", flush=True)
    print("\ncase      peak car az (m/s2)   peak dynamic wheel load / static   span-3 mid az (m/s2)")
    for name, rows in res.items():
        a = np.array(rows)
        m, s = a.mean(axis=0), a.std(axis=0, ddof=1) if len(a) > 1 else np.zeros(3)
        print(f"{name:8s}  {m[0]:.4f} ± {s[0]:.4f}        {m[1]:.4f} ± {s[1]:.4f}"
              f"                      {m[2]:.4f} ± {s[2]:.4f}")


if __name__ == "__main__":
    main()
