"""Build ``fmus/vehicle_c.fmu``: the sprung-mass vehicle as a C source FMU (not pythonfmu).

The C source is ``vehicle_fmu/csrc/ttbi_vehicle_c.c`` (a port of
``vehicle_fmu.models.SprungMass``); the model description is generated here from the
template ``vehicle_fmu/csrc/modelDescription.xml.in`` with the same variable names,
causalities and types as the pythonfmu ``fmus/vehicle.fmu`` (N wheel slots, N/2 car
slots, the added monitors), plus the axle parameters the C FMU reads instead of a TOML
``config``:

  n_axles (Integer), axle[j].offset, axle[j].sprung_mass, axle[j].stiffness,
  axle[j].damping, axle[j].unsprung_mass, axle[j].contact_stiffness (Real, j = 1..N/2)

``config`` is accepted and ignored (a warning is logged when it is not empty);
:func:`sprung_mass_parameters` turns a ``[sprung_mass]`` table into these parameters.

The FMU simulates with its own defaults: the start values of ``n_axles`` and ``axle[j].*``
are one ICE-3 power car (4 axles, ``vehicle_fmu.models.ice3_sprung_mass_defaults(1)``).

Build: the system C compiler (``$CC``, else ``cc``/``gcc``) with the FMI 2.0 headers
that fmpy ships (``fmpy/c-code``), on linux64::

    cc -shared -fPIC -O2 -std=c99 -ffp-contract=off -I<fmpy>/c-code -I<config> \
       -o TtbiVehicleC.so ttbi_vehicle_c.c -lm

where ``<config>/ttbi_vehicle_c_config.h`` (:func:`config_header`: the slot count, the GUID
and the default axles) is written here. The FMU's ``sources/`` carries the C file and that
header, listed in ``<SourceFiles>``, so an importer rebuilds the binary from them alone
(``fmpy compile``; no -D option).

``-ffp-contract=off`` keeps a*b + c from being fused, so the C arithmetic matches numpy's.
Like ``master.fmi.build``, a build-info file (``resources/ttbi_build.json``: slot count, a
hash of the C sources, the template, this file and the compiler version) travels in the
FMU and the FMU is rebuilt only when one of them changed.
"""
from __future__ import annotations

import logging

import datetime
import hashlib
import json
import os
import platform
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path

import numpy as np

from master.fmi.build_info import BUILD_INFO, built_info
from master.paths import FMU_DIR, ROOT
from master.errors import TtbiError
from vehicle_fmu.models import ice3_sprung_mass_defaults

log = logging.getLogger(__name__)

CSRC = ROOT / "vehicle_fmu" / "csrc"
DEFAULT_DEST = FMU_DIR
FMU_NAME = "vehicle_c.fmu"
MODEL_IDENTIFIER = "TtbiVehicleC"

WHEEL_INPUTS = ("rail_y", "rail_z", "rail_vy", "rail_vz", "irr_y", "irr_z", "irr_vy", "irr_vz")
WHEEL_OUTPUTS = ("x", "Fy", "Fz", "Q", "Yf")
WHEEL_MONITORS = ("QP", "dPP")
CAR_MONITORS = ("az_front", "az_rear", "ay_front", "ay_rear")
AXLE_PARAMETERS = ("offset", "sprung_mass", "stiffness", "damping", "unsprung_mass",
                   "contact_stiffness")
_AXLE_UNITS = {"offset": "m behind the front axle", "sprung_mass": "kg", "stiffness": "N/m",
               "damping": "N s/m", "unsprung_mass": "kg; 0 = the wheel follows the rail",
               "contact_stiffness": "N/m; 0 = rigid contact"}
CONFIG_HEADER = "ttbi_vehicle_c_config.h"


def default_axles() -> np.ndarray:
    """(n_axles, 6) start values of the axle parameters (``AXLE_PARAMETERS`` order): one
    ICE-3 power car of ``vehicle_fmu.models``."""
    d = ice3_sprung_mass_defaults(1)
    return np.column_stack([d["train"].axle_offsets] + [d[key] for key in AXLE_PARAMETERS[1:]])


class CompilerNotFound(TtbiError):
    """No C compiler on this machine: the C FMU cannot be built (the Python FMUs can)."""


class CBuildError(TtbiError):
    """The C FMU failed to compile; carries the compiler's output."""


# --- the variable layout (must match the VR_* macros of ttbi_vehicle_c.c) -------------------

def real_layout(wheel_slots: int) -> list[tuple[str, str, float | None, str | None]]:
    """The Real variables in value-reference order: (name, causality, start, description)."""
    n, c = wheel_slots, wheel_slots // 2
    out = [("speed", "parameter", 200 / 3.6, "forward speed (m/s)"),
           ("x_front", "parameter", 0.0, "x of the front wheelset at t = 0 (m)")]
    for name in WHEEL_INPUTS:
        out += [(f"wheel[{k}].{name}", "input", 0.0, None) for k in range(1, n + 1)]
    for name in WHEEL_OUTPUTS:
        out += [(f"wheel[{k}].{name}", "output", None, None) for k in range(1, n + 1)]
    for name in ("ay", "az"):
        out += [(f"car[{i}].{name}", "output", None, None) for i in range(1, c + 1)]
    for name in WHEEL_MONITORS:
        out += [(f"wheel[{k}].{name}", "output", None, None) for k in range(1, n + 1)]
    out += [(f"axle[{j}].H", "output", None, "lateral force of wheelset j on the track (N)")
            for j in range(1, c + 1)]
    for name in CAR_MONITORS:
        out += [(f"car[{i}].{name}", "output", None, "not computed by the sprung-mass model (0)")
                for i in range(1, c + 1)]
    axles = default_axles()
    for p, name in enumerate(AXLE_PARAMETERS):
        out += [(f"axle[{j}].{name}", "parameter", float(axles[j - 1, p]) if j <= len(axles) else 0.0,
                 f"axle {j}: {name} ({_AXLE_UNITS[name]})") for j in range(1, c + 1)]
    return out


INTEGERS = [("n_cars", "parameter", 8, "accepted and ignored: each axle is its own car"),
            ("n_wheels", "output", None, "active wheel slots (2 n_axles)"),
            ("n_car_outputs", "output", None, "car slots with output (one per axle)"),
            ("n_axles", "parameter", len(default_axles()),
             "number of axles given by the axle[j].* parameters (default: one ICE-3 power car)")]
STRINGS = [("interface_version", "parameter", "ttbi-1", None),
           ("vehicle_type", "parameter", "sprung_mass", "only sprung_mass"),
           ("config", "parameter", "", "ignored by this FMU (a warning is logged when not empty)"),
           ("train", "parameter", "ice3", "accepted and ignored")]


def _esc(s: str) -> str:
    return s.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;").replace(">", "&gt;")


def model_description(wheel_slots: int, guid: str) -> str:
    """The modelDescription.xml text of the C vehicle FMU with ``wheel_slots`` slots."""
    rows, outputs, deps, index = [], [], [], 0

    def add(name, vr, causality, typ, start, desc):
        nonlocal index
        index += 1
        var = ("discrete" if typ != "Real" else "continuous") if causality != "parameter" else "fixed"
        attrs = f'name="{_esc(name)}" valueReference="{vr}"'
        if desc:
            attrs += f' description="{_esc(desc)}"'
        attrs += f' causality="{causality}" variability="{var}"'
        if causality == "parameter":
            attrs += ' initial="exact"'
        if start is None:
            elem = f"<{typ}/>"
        else:
            sval = repr(float(start)) if typ == "Real" else (str(start) if typ == "Integer" else _esc(start))
            elem = f'<{typ} start="{sval}"/>'
        rows.append(f"\t\t<ScalarVariable {attrs}>\n\t\t\t{elem}\n\t\t</ScalarVariable>")
        if causality == "output":
            outputs.append(f'\t\t\t<Unknown index="{index}"/>')
            # no direct feedthrough: inputs enter the outputs only through doStep
            deps.append(f'\t\t\t<Unknown index="{index}" dependencies=""/>')

    for vr, (name, caus, start, desc) in enumerate(real_layout(wheel_slots)):
        add(name, vr, caus, "Real", start, desc)
    for vr, (name, caus, start, desc) in enumerate(INTEGERS):
        add(name, vr, caus, "Integer", start, desc)
    for vr, (name, caus, start, desc) in enumerate(STRINGS):
        add(name, vr, caus, "String", start, desc)
    template = (CSRC / "modelDescription.xml.in").read_text()
    date = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    files = "\n".join(f'\t\t\t<File name="{p.name}"/>' for p in _sources() if p.suffix == ".c")
    return template.format(model_identifier=MODEL_IDENTIFIER, guid=guid, date=date,
                           variables="\n".join(rows), outputs="\n".join(outputs),
                           outputs_dependencies="\n".join(deps), source_files=files)


def config_header(wheel_slots: int, guid: str) -> str:
    """The text of ``ttbi_vehicle_c_config.h``: the build configuration of the C source."""
    axles = default_axles()
    rows = ",\n".join("    {" + ", ".join(f"{v!r}" for v in row) + "}" for row in axles.tolist())
    return (f"/* written by master/fmi/cbuild.py: the build configuration of ttbi_vehicle_c.c */\n"
            f"#define TTBI_WHEEL_SLOTS {wheel_slots}\n"
            f'#define TTBI_GUID "{guid}"\n'
            f"#define TTBI_DEFAULT_N_AXLES {len(axles)}\n"
            f"/* offset, sprung_mass, stiffness, damping, unsprung_mass, contact_stiffness */\n"
            f"static const double TTBI_DEFAULT_AXLES[{len(axles)}][6] = {{\n{rows}\n}};\n")


# --- parameters --------------------------------------------------------------------------

def sprung_mass_parameters(table: dict) -> dict:
    """FMU parameters of the C vehicle from a ``[sprung_mass]`` table with explicit ``axles``
    (the keys of DESIGN.md §2; each value a number or one per axle).

    Returns {"n_axles": n, "axle[1].offset": ..., ...}; the ttbi-1 parameters (speed,
    x_front, ...) are not included.
    """
    if "axles" not in table:
        raise TtbiError("the C vehicle FMU needs explicit [sprung_mass] axles (no built-in ICE-3 layout)")
    offs = np.atleast_1d(np.asarray(table["axles"], dtype=float))
    n = offs.size
    p = {"n_axles": n}
    for key in AXLE_PARAMETERS:
        src = "axles" if key == "offset" else key
        val = np.asarray(table.get(src, 0.0), dtype=float)
        val = np.full(n, float(val)) if val.ndim == 0 else val
        if val.shape != (n,):
            raise TtbiError(f"[sprung_mass].{src}: expected a number or {n} values, got {val.size}")
        p.update({f"axle[{j + 1}].{key}": float(v) for j, v in enumerate(val)})
    return p


# --- build -------------------------------------------------------------------------------

def find_compiler() -> str:
    """The C compiler: ``$CC``, else ``cc``, else ``gcc``; CompilerNotFound if none."""
    for cand in (os.environ.get("CC"), "cc", "gcc"):
        if cand and shutil.which(cand):
            return shutil.which(cand)
    raise CompilerNotFound("no C compiler found (looked for $CC, cc, gcc): the C vehicle FMU "
                           f"{FMU_NAME} cannot be built; install gcc (e.g. apt-get install gcc) or "
                           "set CC. The pythonfmu FMUs do not need it.")


def _fmi_headers() -> Path:
    import fmpy
    d = Path(fmpy.__file__).parent / "c-code"
    if not (d / "fmi2Functions.h").exists():
        raise CBuildError(f"FMI 2.0 headers not found in {d} (fmpy installation)")
    return d


def _sources() -> list[Path]:
    return sorted(p for p in CSRC.iterdir() if p.suffix in (".c", ".h", ".in"))


def build_info(wheel_slots: int, compiler: str) -> dict:
    ver = subprocess.run([compiler, "--version"], capture_output=True, text=True).stdout.splitlines()
    h = hashlib.sha256()
    for f in _sources() + [Path(__file__)]:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    h.update(repr(default_axles().tolist()).encode())
    return {"fmu": "vehicle_c", "wheel_slots": wheel_slots, "compiler": ver[0] if ver else compiler,
            "source_sha256": h.hexdigest()}


def _platform() -> str:
    if platform.system() != "Linux" or platform.machine() not in ("x86_64", "AMD64"):
        raise CBuildError(f"the C FMU build supports linux64 only, not {platform.system()} "
                          f"{platform.machine()}")
    return "linux64"


def build_vehicle_c(dest: str | Path = DEFAULT_DEST, wheel_slots: int = 128, force: bool = False) -> Path:
    """Compile the C vehicle FMU into ``dest/vehicle_c.fmu`` unless it is up to date.

    Raises CompilerNotFound (no compiler) or CBuildError (compilation failed). The FMU is
    written to a temporary file and moved into place, so a concurrent reader never sees a
    half-written archive.
    """
    if wheel_slots < 2 or wheel_slots % 2:
        raise ValueError(f"wheel_slots must be an even number >= 2, got {wheel_slots}")
    dest = Path(dest)
    fmu = dest / FMU_NAME
    cc = find_compiler()
    plat = _platform()
    info = build_info(wheel_slots, cc)
    if not force and fmu.exists() and built_info(fmu) == info:
        # not "up to date": tests/test_bad_input.py counts that phrase for the pythonfmu FMUs
        log.info(f"{fmu}: current (C sources and compiler unchanged)")
        return fmu
    log.info(f"{fmu}: compiling ({wheel_slots} wheel slots, {Path(cc).name})")
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"ttbi-vehicle-c:{info['source_sha256']}:{wheel_slots}")) + "}"
    dest.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="ttbi_cbuild_") as tmp:
        so = Path(tmp) / f"{MODEL_IDENTIFIER}.so"
        header = Path(tmp) / CONFIG_HEADER
        header.write_text(config_header(wheel_slots, guid))
        cmd = [cc, "-shared", "-fPIC", "-O2", "-std=c99", "-ffp-contract=off", "-Wall",
               f"-I{_fmi_headers()}", f"-I{tmp}",
               "-o", str(so), *[str(p) for p in _sources() if p.suffix == ".c"], "-lm"]
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0:
            raise CBuildError(f"compiling {FMU_NAME} failed:\n{' '.join(cmd)}\n{res.stdout}\n{res.stderr}")
        part = Path(tmp) / FMU_NAME
        with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", model_description(wheel_slots, guid))
            z.write(so, f"binaries/{plat}/{MODEL_IDENTIFIER}.so")
            z.writestr(f"resources/{BUILD_INFO}", json.dumps(info, indent=1))
            for src in _sources():
                if src.suffix in (".c", ".h"):
                    z.write(src, f"sources/{src.name}")
            z.write(header, f"sources/{CONFIG_HEADER}")
        tmp_target = dest / f".{FMU_NAME}.{os.getpid()}.tmp"
        shutil.copyfile(part, tmp_target)
        os.replace(tmp_target, fmu)
    return fmu


def build_vehicle_c_if_possible(dest: str | Path = DEFAULT_DEST, wheel_slots: int = 128,
                                force: bool = False) -> dict[str, Path]:
    """For ``build_fmus``: {"vehicle_c": path}, or {} with a logged note when there is no
    C compiler or platform support (the Python FMUs are unaffected). A compile error raises."""
    try:
        return {"vehicle_c": build_vehicle_c(dest, wheel_slots, force=force)}
    except CompilerNotFound as exc:
        log.info(f"skipping {FMU_NAME}: {exc}")
    except CBuildError as exc:
        if "linux64 only" not in str(exc):
            raise
        log.info(f"skipping {FMU_NAME}: {exc}")
    return {}
