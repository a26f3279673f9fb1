"""SSP 1.0 export of a scenario's system, and a run of such an archive in libcosim.

``export_ssp(scn, out)`` writes an ``.ssp`` archive (a zip) holding

* ``SystemStructure.ssd``: one system with two components, ``vehicle`` and ``bridge``
  (``resources/vehicle.fmu``, ``resources/bridge.fmu``), their connectors, and the
  connections of the active wheel slots k = 1..n_wheels::

      vehicle.wheel[k].x/Fy/Fz            -> bridge.wheel[k].x/Fy/Fz
      bridge.wheel[k].rail_y/z/vy/vz      -> vehicle.wheel[k].rail_y/z/vy/vz

  and a ``DefaultExperiment`` (start, stop) with the Open Simulation Platform annotation
  ``osp:FixedStepAlgorithm baseStepSize = macro_step`` (read by libcosim);
* ``resources/vehicle.ssv``, ``resources/bridge.ssv``: the scenario's FMU parameters as
  SSV 1.0 parameter sets, bound to the components by ``ssd:ParameterBindings``.

What the archive cannot carry: our master's static initialization loop, the track
irregularity the master injects at every wheel (the export refuses a scenario with one
unless ``ignore_irregularity=True``), and the coupling scheme (an SSP master uses its
own; libcosim's fixed-step algorithm is a Jacobi scheme in which the bridge receives the
wheel positions of the start of the step). A ``config`` parameter is a path on this
machine: the archive refers to it, it does not contain it.

``run_ssp_libcosim(ssp, variables, n_steps)`` runs an archive in libcosim (libcosimpy,
the optional extra ``external``) in a child process and returns the recorded histories.
The child writes its results and leaves by ``os._exit``: libcosim frees the FMUs when
the execution is destroyed, and unloading a PythonFMU binary from a live interpreter
crashed the process in teardown (seen here: "corrupted double-linked list").
"""
from __future__ import annotations

import logging

import json
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from master.paths import ROOT
from master.fmi.contract import (BRIDGE_WHEEL_OUTPUTS, check_bridge,
                             check_vehicle)
from master.errors import TtbiError
from master.cosim.setup import n_steps_for
from master.fmi.instance import FmuInstance
from master.fmi.pool import fmu_paths
from master.fmi.slaves import FmuVehicle
from master.scenario.resolve import bridge_parameters, vehicle_parameters

log = logging.getLogger(__name__)

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
TO_BRIDGE = ("x", "Fy", "Fz")
TO_VEHICLE = BRIDGE_WHEEL_OUTPUTS  # rail_y, rail_z, rail_vy, rail_vz


def _q(s) -> str:
    return quoteattr(str(s))


def _ssv(name: str, params: dict, types: dict) -> str:
    rows = []
    for key, value in params.items():
        typ = types[key]
        if typ == "Real":
            val = repr(float(value))
        elif typ in ("Integer", "Enumeration"):
            val, typ = str(int(value)), "Integer"
        elif typ == "Boolean":
            val = "true" if value else "false"
        else:
            val = str(value)
        rows.append(f'    <ssv:Parameter name={_q(key)}><ssv:{typ} value={_q(val)}/></ssv:Parameter>')
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            f'<ssv:ParameterSet xmlns:ssv="{NS["ssv"]}" version="1.0" name={_q(name)}>\n'
            "  <ssv:Parameters>\n" + "\n".join(rows) + "\n  </ssv:Parameters>\n</ssv:ParameterSet>\n")


def _connectors(iface, names: list[str]) -> str:
    md = {v.name: v for v in iface.model_description.modelVariables}
    out = []
    for n in names:
        v = md[n]
        kind = v.causality if v.causality in ("input", "output", "parameter") else "output"
        out.append(f'          <ssd:Connector name={_q(n)} kind="{kind}"><ssc:{v.type}/></ssd:Connector>')
    return "\n".join(out)


def vehicle_layout(viface, params: dict, t0: float = 0.0) -> tuple[int, np.ndarray]:
    """n_wheels and the wheel positions x(t0) (m, (n_wheels,)) of the vehicle FMU for these
    parameters, through FMI (enter initialization mode, read, free)."""
    with FmuInstance(viface, "vehicle") as f:
        v = FmuVehicle(f, params)
        v.init_begin(t0)
        return int(v.n_wheels), np.array(v.x0, dtype=float)


def system_structure(scn, n_wheels: int, viface, biface, n_steps: int) -> str:
    """The SystemStructure.ssd text for the scenario (FMUs under resources/)."""
    h, t0 = scn.run.macro_step, scn.run.t0
    wheels = range(1, n_wheels + 1)
    v_out = [f"wheel[{k}].{n}" for k in wheels for n in TO_BRIDGE]
    v_in = [f"wheel[{k}].{n}" for k in wheels for n in TO_VEHICLE]
    v_mon = [f"car[{i}].az" for i in range(1, min(viface.n_groups, max(1, n_wheels // 2)) + 1)]
    b_out = [f"span[{i}].{n}" for i in range(1, scn.bridge.n_spans + 1) for n in ("mid_y", "mid_z", "mid_ay", "mid_az")]
    conns = [f'      <ssd:Connection startElement="vehicle" startConnector={_q(f"wheel[{k}].{n}")} '
             f'endElement="bridge" endConnector={_q(f"wheel[{k}].{n}")}/>' for k in wheels for n in TO_BRIDGE]
    conns += [f'      <ssd:Connection startElement="bridge" startConnector={_q(f"wheel[{k}].{n}")} '
              f'endElement="vehicle" endConnector={_q(f"wheel[{k}].{n}")}/>' for k in wheels for n in TO_VEHICLE]
    desc = (f"ttbi scenario {scn.run.name}: vehicle and bridge FMUs of ttbi-1, {n_wheels} active wheel "
            f"slots; fixed step {h} s; no track irregularity (injected by the ttbi master only)")
    return f'''<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="{NS['ssd']}" xmlns:ssc="{NS['ssc']}" xmlns:ssv="{NS['ssv']}" xmlns:osp="{NS['osp']}" version="1.0" name={_q(scn.run.name)} generationTool="ttbi export-ssp">
  <ssd:System name="train_bridge" description={_q(desc)}>
    <ssd:Elements>
      <ssd:Component name="vehicle" type="application/x-fmu-sharedlibrary" source="resources/vehicle.fmu">
        <ssd:Connectors>
{_connectors(viface, v_in + v_out + v_mon)}
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding type="application/x-ssp-parameter-set" source="resources/vehicle.ssv"/>
        </ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="bridge" type="application/x-fmu-sharedlibrary" source="resources/bridge.fmu">
        <ssd:Connectors>
{_connectors(biface, [f"wheel[{k}].{n}" for k in wheels for n in TO_BRIDGE] + [f"wheel[{k}].{n}" for k in wheels for n in TO_VEHICLE] + b_out)}
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding type="application/x-ssp-parameter-set" source="resources/bridge.ssv"/>
        </ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
{chr(10).join(conns)}
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="{t0!r}" stopTime="{t0 + n_steps * h!r}">
    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{h!r}"/></osp:Algorithm>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
'''


def export_ssp(scn, out: str | Path | None = None, ignore_irregularity: bool = False) -> Path:
    """Write the scenario's vehicle–bridge system as an SSP 1.0 archive; returns its path.

    ``out`` defaults to ``./<run name>.ssp``. Raises TtbiError when the scenario has a track
    irregularity (the archive cannot carry it) unless ``ignore_irregularity``.
    """
    if scn.irregularity.type != "none" and not ignore_irregularity:
        raise TtbiError(f"scenario {scn.run.name!r} has a track irregularity ({scn.irregularity.type}): "
                        "an SSP archive cannot carry it (our master injects it at every wheel); "
                        "export with ignore_irregularity=True (--ignore-irregularity) to drop it")
    vpath, bpath = fmu_paths(scn)
    viface, biface = check_vehicle(vpath), check_bridge(bpath)
    vpar, bpar = vehicle_parameters(scn), bridge_parameters(scn)
    nw, x0 = vehicle_layout(viface, vpar, scn.run.t0)
    n_steps = n_steps_for(scn, float(np.min(x0)))
    out = Path(out) if out else Path.cwd() / f"{scn.run.name}.ssp"
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", system_structure(scn, nw, viface, biface, n_steps))
        z.write(vpath, "resources/vehicle.fmu")
        z.write(bpath, "resources/bridge.fmu")
        z.writestr("resources/vehicle.ssv", _ssv("vehicle", vpar, viface.types))
        z.writestr("resources/bridge.ssv", _ssv("bridge", bpar, biface.types))
    return out


# --- running an archive in libcosim ----------------------------------------------------

def _libcosim_child(ssp: str, step: float, n_steps: int, variables: list, out: str) -> None:
    """In the child process: load, run, record ``variables`` [(component, name)] after
    every step, write ``out`` (.npz) and leave without tearing libcosim down."""
    import os
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
        log_output_level(CosimLogLevel.ERROR)
        ex = CosimExecution.from_ssp_file(ssp, step_size=int(round(step * 1e9)))
        obs = CosimObserver.create_last_value()
        ex.add_observer(obs)
        index = {s.name.decode(): s.index for s in ex.slave_infos()}
        refs = {}
        for comp, name in variables:
            vars_ = {v.name.decode(): v.reference for v in ex.slave_variables(index[comp])}
            refs[(comp, name)] = vars_[name]
        rec = np.zeros((n_steps + 1, len(variables)))

        def sample(n):
            for j, (comp, name) in enumerate(variables):
                rec[n, j] = obs.last_real_values(index[comp], [refs[(comp, name)]])[0]

        for n in range(n_steps):
            ok = ex.step(1)
            if not ok:
                raise RuntimeError(f"libcosim step {n} failed: {ex.status()}")
            sample(n + 1)
        np.savez(out, values=rec, status=str(ex.status()))
        sys.stdout.flush()
        os._exit(0)
    except BaseException as exc:  # noqa: BLE001 - reported to the parent through the file
        Path(out + ".err").write_text(f"{type(exc).__name__}: {exc}")
        sys.stdout.flush()
        os._exit(1)


def run_ssp_libcosim(ssp: str | Path, variables: list[tuple[str, str]], n_steps: int, step: float,
                     timeout: float = 600.0) -> np.ndarray:
    """Run an SSP archive in libcosim (fixed step ``step`` s, ``n_steps`` steps) and return
    the Real ``variables`` [(component, name)] after every step, shape (n_steps + 1, nv)
    (row 0 is left 0: libcosim's observer has values only after a step).

    Needs libcosimpy (``pip install -e '.[external]'``); raises TtbiError otherwise or when
    the run fails.
    """
    try:
        import libcosimpy  # noqa: F401
    except ImportError:
        raise TtbiError("libcosimpy is not installed: pip install -e '.[external]'") from None
    with tempfile.TemporaryDirectory(prefix="ttbi_libcosim_") as tmp:
        out = str(Path(tmp) / "rec.npz")
        code = ("import json, sys; from master.studies.ssp import _libcosim_child; a = json.loads(sys.argv[1]); "
                "_libcosim_child(a['ssp'], a['step'], a['n'], [tuple(v) for v in a['vars']], a['out'])")
        arg = json.dumps({"ssp": str(ssp), "step": step, "n": int(n_steps), "vars": variables, "out": out})
        res = subprocess.run([sys.executable, "-c", code, arg], capture_output=True, text=True,
                             timeout=timeout, cwd=str(ROOT))
        if not Path(out).exists():
            err = Path(out + ".err")
            why = err.read_text() if err.exists() else f"exit status {res.returncode}"
            raise TtbiError(f"libcosim run of {ssp} failed: {why}\n{res.stdout[-2000:]}\n{res.stderr[-2000:]}")
        return np.load(out)["values"]
