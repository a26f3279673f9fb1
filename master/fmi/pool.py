"""FMU instances for crossings: a fresh checked pair, or this process's pool that makes a
pair once and ``fmi2Reset``s it between crossings (STYLE.md habit 3).

Both hand out a :class:`Pair` as a context manager; the crossing marks it ``failed`` when
the run stopped early. On leaving: a fresh pair is always freed (and its extracted files
removed); a pooled pair is terminated and kept after a good run, and freed and forgotten
after a failed one or an exception (the next crossing gets a new pair).
"""
from __future__ import annotations

import atexit
import logging
import shutil
from pathlib import Path

from master.fmi.build import build_fmus
from master.fmi.capacity import check_capacity
from master.fmi.contract import check_bridge, check_vehicle
from master.fmi.instance import FmuInstance
from master.scenario.spec import Scenario

log = logging.getLogger(__name__)


def fmu_paths(scn: Scenario) -> tuple[Path, Path]:
    """The scenario's (vehicle, bridge) FMUs; our own are (re)built when missing or out of date."""
    v, b = scn.vehicle.fmu, scn.bridge.fmu
    if not v or not b:
        built = build_fmus()
        v, b = v or built["vehicle"], b or built["bridge"]
    return Path(v), Path(b)


def _instantiate_pair(scn: Scenario) -> tuple[FmuInstance, FmuInstance]:
    """Both FMUs checked against the contract and instantiated; nothing leaks on failure."""
    vpath, bpath = fmu_paths(scn)
    viface, biface = check_vehicle(vpath), check_bridge(bpath)
    check_capacity(scn, viface, biface)      # the train and the spans fit the FMUs' slots
    vf = FmuInstance(viface, "vehicle")
    try:
        vf.instantiate()
        bf = FmuInstance(biface, "bridge")
        try:
            bf.instantiate()
        except BaseException:
            bf.close()
            raise
    except BaseException:
        vf.close()
        raise
    return vf, bf


class Pair:
    """A vehicle and a bridge instance for one crossing (``vehicle``, ``bridge``)."""

    def __init__(self, vehicle: FmuInstance, bridge: FmuInstance, pool: "InstancePool | None" = None,
                 key=None):
        self.vehicle, self.bridge = vehicle, bridge
        self.failed = False
        self._pool, self._key = pool, key

    def __enter__(self) -> "Pair":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._pool is None:
            try:
                self.vehicle.close()
            finally:
                self.bridge.close()
            return
        ok = False
        try:
            if exc_type is None and not self.failed:
                self.vehicle.terminate()
                self.bridge.terminate()
                ok = True
        finally:
            if not ok:
                self._pool.discard(self._key)


def fresh_pair(scn: Scenario) -> Pair:
    """A new pair for one crossing, freed when the ``with`` block ends."""
    return Pair(*_instantiate_pair(scn))


class InstancePool:
    """This process's FMU instances by (vehicle FMU, bridge FMU), made once and reset per
    crossing."""

    def __init__(self):
        self.slots = {}

    def lease(self, scn: Scenario) -> Pair:
        """The pooled pair for ``scn``'s FMUs, reset if it was used before."""
        key = (scn.vehicle.fmu, scn.bridge.fmu)
        slot = self.slots.get(key)
        if slot is None:
            vf, bf = _instantiate_pair(scn)
            slot = self.slots[key] = {"v": vf, "b": bf, "used": False}
        elif slot["used"]:
            slot["v"].reset()
            slot["b"].reset()
        slot["used"] = True
        return Pair(slot["v"], slot["b"], self, key)

    def discard(self, key) -> None:
        slot = self.slots.pop(key, None)
        if slot:
            for f in (slot["v"], slot["b"]):
                try:
                    f.close()
                except Exception:  # noqa: BLE001 - freeing a broken instance must not mask the error
                    log.debug("freeing a failed instance raised", exc_info=True)

    def close(self) -> None:
        """Free every pooled instance (the serial study runner does at its end)."""
        for key in list(self.slots):
            self.discard(key)

    def forget_files(self) -> None:
        """At interpreter exit: remove the extracted folders only. Freeing PythonFMU
        instances while the interpreter finalizes aborted the process (heap corruption
        seen after another instance had been freed), so no FMI call is made here."""
        for slot in self.slots.values():
            for f in (slot["v"], slot["b"]):
                if f.unzipdir:
                    shutil.rmtree(f.unzipdir, ignore_errors=True)


POOL = InstancePool()
atexit.register(POOL.forget_files)
