"""Build ``fmus/vehicle.fmu`` and ``fmus/bridge.fmu`` with pythonfmu.

The slave script and its model package travel as FMU resources; a build-info file
(``ttbi_build.json``: slot counts and a hash of every source file) travels with them,
so a rebuild happens only when a source or a build option changed.
"""
from __future__ import annotations

import logging

import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import pythonfmu
from master.fmi.build_info import BUILD_INFO, built_info
from master.fmi.cbuild import build_vehicle_c_if_possible
from master.paths import FMU_DIR, ROOT

log = logging.getLogger(__name__)

DEFAULT_DEST = FMU_DIR
# CoSimulation capability flags (the slaves save and restore their full model state)
OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}

# name -> (slave script, packages shipped as resources)
FMUS = {
    "vehicle": ("vehicle_fmu/vehicle_slave.py", ["vehicle_fmu"]),
    "bridge": ("bridge_fmu/bridge_slave.py", ["bridge_fmu", "vehicle_fmu/fmi_base.py"]),
}


def _sources(name: str) -> list[Path]:
    script, extra = FMUS[name]
    files = {ROOT / script}
    for item in extra:
        p = ROOT / item
        # parameter files (TOML) ship with the model and change its defaults too
        # subpackages too: the whole folder travels as a resource
        files |= (set(p.rglob("*.py")) | set(p.rglob("*.toml"))) if p.is_dir() else {p}
    return sorted(files)


def build_info(name: str, wheel_slots: int, span_slots: int) -> dict:
    h = hashlib.sha256()
    for f in _sources(name):
        h.update(str(f.relative_to(ROOT)).encode())
        h.update(f.read_bytes())
    h.update(pythonfmu.__version__.encode())
    return {"fmu": name, "wheel_slots": wheel_slots, "span_slots": span_slots,
            "pythonfmu": pythonfmu.__version__, "options": OPTIONS, "source_sha256": h.hexdigest()}


def _build_one(name: str, dest: Path, info: dict) -> None:
    """Run pythonfmu in a subprocess: its builder puts the script folder on sys.path and
    imports the slave module by file name, which must not leak into this process."""
    script, extra = FMUS[name]
    with tempfile.TemporaryDirectory(prefix="ttbi_build_") as tmp:
        tmp = Path(tmp)
        (tmp / BUILD_INFO).write_text(json.dumps(info, indent=1))
        project = [ROOT / Path(script).parent, tmp / BUILD_INFO]
        for item in extra:
            p = ROOT / item
            if p.is_file():  # a single shared module: ship it inside its package folder
                pkg = tmp / p.parent.name
                pkg.mkdir(exist_ok=True)
                (pkg / "__init__.py").write_text("")
                (pkg / p.name).write_bytes(p.read_bytes())
                if pkg not in project:
                    project.append(pkg)
        code = ("import sys; from pythonfmu.builder import FmuBuilder; "
                "FmuBuilder.build_FMU(sys.argv[1], dest=sys.argv[2], project_files=sys.argv[3:], "
                f"**{OPTIONS!r})")
        res = subprocess.run([sys.executable, "-c", code, str(ROOT / script), str(dest),
                              *map(str, project)], capture_output=True, text=True, cwd=tmp)
        if res.returncode != 0:
            raise RuntimeError(f"building {dest.name} failed:\n{res.stdout}\n{res.stderr}")


DEFAULT_WHEEL_SLOTS, DEFAULT_SPAN_SLOTS = 128, 10


def _kept_slots(dest: Path) -> tuple[int, int]:
    """The slot counts of the FMUs already in ``dest`` (a larger ``ttbi build-fmus`` is kept by
    later runs), else the defaults."""
    info = built_info(dest / "bridge.fmu") or {}
    return (int(info.get("wheel_slots", DEFAULT_WHEEL_SLOTS)), int(info.get("span_slots", DEFAULT_SPAN_SLOTS)))


def build_fmus(dest: str | Path = DEFAULT_DEST, wheel_slots: int | None = None, span_slots: int | None = None,
               force: bool = False) -> dict[str, Path]:
    """Build the vehicle and bridge FMUs into ``dest``; skip those that are up to date.

    ``wheel_slots``, ``span_slots``: None keeps those of the FMUs already in ``dest`` (so the FMUs
    of ``ttbi build-fmus --wheel-slots N`` stay N-slot FMUs when a run rebuilds them after a
    source change), else the defaults 128 and 10. Returns {"vehicle": path, "bridge": path},
    plus "vehicle_c" (the C source vehicle of ``master.fmi.cbuild``) when a C compiler is available.
    """
    dest = Path(dest)
    kept = _kept_slots(dest)
    wheel_slots = kept[0] if wheel_slots is None else wheel_slots
    span_slots = kept[1] if span_slots is None else span_slots
    if wheel_slots < 2 or wheel_slots % 2:
        raise ValueError(f"wheel_slots must be an even number >= 2, got {wheel_slots}")
    if span_slots < 1:
        raise ValueError(f"span_slots must be >= 1, got {span_slots}")
    dest.mkdir(parents=True, exist_ok=True)
    out = {}
    for name in FMUS:
        fmu = dest / f"{name}.fmu"
        info = build_info(name, wheel_slots, span_slots)
        if not force and fmu.exists() and built_info(fmu) == info:
            log.info(f"{fmu}: up to date")
        else:
            log.info(f"{fmu}: building ({wheel_slots} wheel slots, {span_slots} span slots)")
            _build_one(name, fmu, info)
        out[name] = fmu
    # the C source vehicle (issue 9): skipped with a note when there is no C compiler
    out.update(build_vehicle_c_if_possible(dest, wheel_slots, force=force))
    return out
