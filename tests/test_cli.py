"""The thin CLI: each report command runs on a small scenario and writes its files."""
import numpy as np
import pytest

from master.cli import main


@pytest.fixture
def slab_scenario(tmp_path):
    p = tmp_path / "slab.toml"
    p.write_text('[run]\nname = "slab"\n[bridge]\nn_spans = 2\ntrack = "slab"\nbridge_start = 200.2\n')
    return p


def test_modes_report(slab_scenario, tmp_path, capsys):
    out = tmp_path / "modes.csv"
    assert main(["modes", str(slab_scenario), "--n", "6", "--out", str(out)]) == 0
    rows = out.read_text().splitlines()
    assert len(rows) == 7, rows
    f = np.array([float(r.split(",")[1]) for r in rows[1:]])
    assert np.all(np.diff(f) >= 0) and f[0] > 1.0, f


def test_track_deformation_report(slab_scenario, tmp_path):
    out = tmp_path / "td"
    assert main(["track-deformation", str(slab_scenario), "--camber", "0.008",
                 "--pier-offsets", "0.003", "--out", str(out)]) == 0
    x, y_left, z_left = np.loadtxt(out / "rail_deformation.csv", delimiter=",", skiprows=1,
                                   usecols=(0, 1, 2), unpack=True)   # x, y_left, z_left (m)
    mid1 = np.argmin(np.abs(x - (200.2 + 16.25)))
    assert z_left[mid1] == pytest.approx(0.008, rel=0.02), z_left[mid1]
    pier = np.argmin(np.abs(x - (200.2 + 32.5)))
    assert y_left[pier] == pytest.approx(0.003, rel=0.05), y_left[pier]
    assert (out / "rail_deformation.png").exists()
    assert main(["track-deformation", str(slab_scenario), "--pier-offsets", "0.1,0.2"]) == 2


def test_set_overrides_a_scenario_value(slab_scenario, tmp_path, capsys):
    """``--set bridge.n_spans=3`` on the 2-span file: the third span's mid-span rail follows the
    camber (on the 2-span bridge that point is approach track, z = 0); a malformed or unknown
    override is an error naming it (exit 2), not ignored."""
    out = tmp_path / "td3"
    assert main(["track-deformation", str(slab_scenario), "--camber", "0.008", "--set", "bridge.n_spans=3",
                 "--out", str(out)]) == 0
    x, z_left = np.loadtxt(out / "rail_deformation.csv", delimiter=",", skiprows=1, usecols=(0, 2), unpack=True)
    mid3 = np.argmin(np.abs(x - (200.2 + 2.5 * 32.5)))
    assert z_left[mid3] == pytest.approx(0.008, rel=0.02), z_left[mid3]
    capsys.readouterr()
    assert main(["modes", str(slab_scenario), "--set", "bridge.n_spanz=3"]) == 2
    assert "n_spanz" in capsys.readouterr().err
    assert main(["modes", str(slab_scenario), "--set", "n_spans=3"]) == 2
    assert "expected SECTION.KEY=VALUE" in capsys.readouterr().err


def test_apply_overrides_parses_toml_values_and_reports_bad_entries():
    from master.errors import ScenarioError
    from master.scenario.load import apply_overrides
    d = apply_overrides({"run": {"name": "a"}}, ["run.name=b", "irregularity.n_terms=5", "deformation.pga_g=0.3",
                                                 "run.coupling=iqn-ils", "sweep.x_values=[0.1, 0.2]",
                                                 'bridge.track="girder"', "run.quiet=true",
                                                 "vehicle.config=../cfg/lm-60kg.toml"])
    assert d == {"run": {"name": "b", "coupling": "iqn-ils", "quiet": True}, "irregularity": {"n_terms": 5},
                 "vehicle": {"config": "../cfg/lm-60kg.toml"},
                 "deformation": {"pga_g": 0.3}, "sweep": {"x_values": [0.1, 0.2]}, "bridge": {"track": "girder"}}
    with pytest.raises(ScenarioError) as ei:
        apply_overrides({"run": {"name": "a"}}, ["run", "run.name.x=1", "run.name=two words", ".x=1",
                                                 "sweep.x_values=[0.1, 0.2"])
    msg = str(ei.value)
    assert "5 problem(s)" in msg and "run.name is a value, not a table" in msg and "not a TOML value" in msg, msg
