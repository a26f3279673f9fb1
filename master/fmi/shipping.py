"""FMUs shipped to the workers of a study as bytes: no shared file system is assumed.

The client reads the scenario's two FMUs once (:func:`pack`); the pickled :class:`FmuPack`
travels to every Dask worker with the study's other constant arguments; on a worker,
:meth:`FmuPack.scenario` writes each FMU once into that worker's own cache folder (named by
the FMU's SHA-256, so a worker serves many studies without mixing them) and returns the
scenario pointing at those copies. A worker needs only the installed ``ttbi`` package.
"""
from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

from master.fmi.pool import fmu_paths
from master.scenario.spec import Scenario


@dataclass(frozen=True)
class FmuPack:
    """The bytes of a scenario's vehicle and bridge FMUs."""
    vehicle: bytes
    bridge: bytes

    @staticmethod
    def _local(data: bytes) -> Path:
        digest = hashlib.sha256(data).hexdigest()
        folder = Path(tempfile.gettempdir()) / "ttbi-shipped-fmus"
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"{digest[:16]}.fmu"
        if not path.is_file():
            tmp = path.with_name(f".{path.name}.{os.getpid()}")
            tmp.write_bytes(data)
            os.replace(tmp, path)              # atomic: workers on one machine may race here
        return path

    def scenario(self, scn: Scenario) -> Scenario:
        """``scn`` with its FMUs replaced by this worker's local copies of the shipped ones."""
        return replace(scn, vehicle=replace(scn.vehicle, fmu=str(self._local(self.vehicle))),
                       bridge=replace(scn.bridge, fmu=str(self._local(self.bridge))))


def pack(scn: Scenario) -> FmuPack:
    """The scenario's FMUs (ours built if needed, in the client) as an :class:`FmuPack`."""
    v, b = fmu_paths(scn)
    return FmuPack(v.read_bytes(), b.read_bytes())
