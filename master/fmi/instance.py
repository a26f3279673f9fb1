"""The FMU boundary: one co-simulation FMU instance driven through fmpy.

* one place turns a bad FMI status into :class:`~master.errors.FMUCallError`
  (function, status, time, and the FMU's last log messages);
* vectorised Real access through fmpy's raw ctypes functions with preallocated
  buffers (``RealPort``): no per-value Python work in the hot loop;
* a context manager that always frees the instance and removes the extracted
  folder, also when a run fails.
"""
from __future__ import annotations

import ctypes
import itertools
import os
import re
import shutil
import tempfile
from collections import deque
from pathlib import Path

import numpy as np
from fmpy import extract
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2False, fmi2True)

from master.fmi.contract import Interface
from master.errors import FMUCallError, TtbiError

_STATUS_ERROR = 2  # fmi2Discard and worse stop the run; warnings pass
_libc = ctypes.CDLL(None)
_calloc = _libc.calloc
_calloc.restype, _calloc.argtypes = ctypes.c_void_p, [ctypes.c_size_t, ctypes.c_size_t]
_free = _libc.free
_free.argtypes = [ctypes.c_void_p]


_LOGS: dict[str, "FmuInstance"] = {}
_LOADED = False   # an FMU's shared library was loaded into this process (exit_process)


def exit_process(status: int) -> None:
    """End the process with ``status`` after flushing the standard streams, without the
    interpreter's teardown if an FMU library was loaded here.

    PythonFMU binaries embed the Python slave in the host interpreter; during the teardown
    (module and C-library destructors after ``atexit``) the process sporadically aborted
    with "corrupted double-linked list" (exit status 134), after every result had been
    written: seen on 2026-12-15 in 7 of 9 runs of one pytest selection, then not again in
    15 (no backtrace could be caught). Skipping the teardown with ``os._exit`` keeps the
    exit status that of the work itself. Without a loaded FMU this is ``sys.exit``.
    """
    import os
    import sys
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # noqa: BLE001 - a closed stream must not change the status
            pass
    if _LOADED:
        os._exit(int(status))
    sys.exit(int(status))
_SERIAL = itertools.count(1)
_LEVELS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")


def _log_message(env, instance, status, category, message):
    name = instance.decode("utf-8", "replace") if instance else ""
    text = message.decode("utf-8", "replace") if message else ""
    fmu = _LOGS.get(name)
    if fmu is not None:
        fmu.log.append(f"[{_LEVELS[status] if 0 <= status < 6 else status}] {text}")
        if status >= 3:  # an Error logged by a call that itself returned OK still fails it
            fmu.error_logged = True


_LOGGER = fmi2CallbackLoggerTYPE(_log_message)


class RealPort:
    """A fixed list of Real value references with a preallocated value buffer.

    ``values`` is a float64 numpy array of shape (n,) shared with the ctypes buffer:
    ``get()`` fills it from the FMU, ``set()`` sends it.
    """

    def __init__(self, fmu: "FmuInstance", vrs: np.ndarray):
        self.fmu = fmu
        self.vrs = np.ascontiguousarray(vrs, dtype=np.uint32)
        self.n = len(self.vrs)
        self.values = np.zeros(self.n)
        self._vr_p = self.vrs.ctypes.data_as(ctypes.POINTER(ctypes.c_uint32))
        self._val_p = self.values.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        f = fmu._raw
        self._get, self._set = f["fmi2GetReal"], f["fmi2SetReal"]

    def get(self) -> np.ndarray:
        status = self._get(self.fmu.component, self._vr_p, self.n, self._val_p)
        if status >= _STATUS_ERROR or self.fmu.error_logged:
            self.fmu.fail("fmi2GetReal", max(status, 3))
        return self.values

    def set(self, values: np.ndarray | None = None) -> None:
        if values is not None:
            self.values[:] = values
        status = self._set(self.fmu.component, self._vr_p, self.n, self._val_p)
        if status >= _STATUS_ERROR or self.fmu.error_logged:
            self.fmu.fail("fmi2SetReal", max(status, 3))


class FmuInstance:
    """One instance of a co-simulation FMU, checked against the contract beforehand.

    Call order: ``with FmuInstance(...) as f:`` → ``set_parameters`` → ``enter_init``
    (setup + enter initialization mode) → ``RealPort`` get/set → ``exit_init`` →
    ``do_step`` … ; ``reset()`` returns to the instantiated state for the next sample.
    """

    def __init__(self, interface: Interface, instance_name: str | None = None,
                 unzipdir: str | Path | None = None):
        self.interface = interface
        self.name = Path(interface.path).name
        self.instance_name = f"{instance_name or interface.role}-{next(_SERIAL)}"
        self._own_dir = unzipdir is None
        self.log = deque(maxlen=200)
        self.error_logged = False
        self.time: float | None = None
        self.component = None
        self.unzipdir = str(unzipdir) if unzipdir else tempfile.mkdtemp(prefix="ttbi-fmu-")
        self._slave = self._load()
        self._raw = self._slave._functions
        self._callbacks = self._make_callbacks()

    # --- lifetime ------------------------------------------------------------------------
    def _load(self) -> FMU2Slave:
        """Extract the FMU (into our own folder) and load its binary; on failure return to the
        working directory, remove the folder and raise one TtbiError with the reason (fmpy's
        internals are no help)."""
        global _LOADED
        md = self.interface.model_description
        cwd = os.getcwd()
        try:
            if self._own_dir:
                extract(self.interface.path, unzipdir=self.unzipdir)
            slave = FMU2Slave(guid=md.guid, unzipDirectory=self.unzipdir,
                              modelIdentifier=md.coSimulation.modelIdentifier,
                              instanceName=self.instance_name)
        except Exception as exc:  # noqa: BLE001 - fmpy raises plain exceptions (bad zip, dlopen)
            os.chdir(cwd)  # fmpy changed into binaries/<platform> and stays there when loading fails
            reason = str(exc).replace(self.unzipdir + os.sep, "") or type(exc).__name__
            # fmpy: "Failed to load shared library L. L: <dlerror>" -> "L: <dlerror>"
            reason = re.sub(r"Failed to load shared library (\S+)\. \1: ", r"\1: ", reason)
            self._remove_files()
            raise TtbiError(f"{self.interface.path}: cannot load the FMU: {reason}") from None
        except BaseException:  # an interrupt: no folder left behind either
            os.chdir(cwd)
            self._remove_files()
            raise
        _LOADED = True
        return slave

    def _remove_files(self) -> None:
        if self._own_dir and self.unzipdir:
            shutil.rmtree(self.unzipdir, ignore_errors=True)
            self.unzipdir = None

    def _make_callbacks(self):
        # fmpy's varargs-formatting proxy keeps one logger per process, so every instance
        # gets the same Python logger, which files each message by the instance name.
        _LOGS[self.instance_name] = self
        cb = fmi2CallbackFunctions()
        cb.logger = _LOGGER
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(_free)
        try:
            from fmpy.logging import addLoggerProxy
            addLoggerProxy(ctypes.byref(cb))
        except Exception:  # pragma: no cover - proxy missing: messages stay unformatted
            pass
        return cb

    def instantiate(self) -> None:
        try:
            self._slave.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception as exc:
            raise FMUCallError(self.name, "fmi2Instantiate", 3, None, list(self.log) + [str(exc)]) from None
        self.component = self._slave.component

    def __enter__(self) -> "FmuInstance":
        self.instantiate()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Free the instance and the extracted files; safe to call twice."""
        try:
            if self.component is not None:
                self._raw["fmi2FreeInstance"](self.component)
                self.component = None
            # The shared library is not unloaded: a PythonFMU binary embeds the Python
            # slave, and unloading it (dlclose) while the interpreter still holds objects
            # created through it crashed the garbage collector (seen in CI). One handle
            # per instance stays open; studies reuse instances with reset().
            self._slave = None
        finally:
            _LOGS.pop(self.instance_name, None)
            self._remove_files()

    # --- status --------------------------------------------------------------------------
    def fail(self, function: str, status: int):
        raise FMUCallError(self.name, function, status, self.time, list(self.log))

    def _call(self, fname: str, *args) -> None:
        status = self._raw[fname](self.component, *args)
        if status >= _STATUS_ERROR or self.error_logged:
            self.fail(fname, max(status, 3))

    # --- FMI calls -----------------------------------------------------------------------
    def set_parameters(self, values: dict) -> None:
        """Set parameters by name; the type comes from the model description."""
        iface = self.interface
        for name, value in values.items():
            vr = [iface.vr[name]]
            typ = iface.types[name]
            try:
                if typ == "Real":
                    self._slave.setReal(vr, [float(value)])
                elif typ in ("Integer", "Enumeration"):
                    self._slave.setInteger(vr, [int(value)])
                elif typ == "Boolean":
                    self._slave.setBoolean(vr, [bool(value)])
                else:
                    self._slave.setString(vr, [str(value)])
            except Exception:
                raise FMUCallError(self.name, f"fmi2Set{typ}({name})", 3, self.time, list(self.log)) from None
            if self.error_logged:
                self.fail(f"fmi2Set{typ}({name})", 3)

    def get_integer(self, name: str) -> int:
        try:
            value = int(self._slave.getInteger([self.interface.vr[name]])[0])
        except Exception:
            raise FMUCallError(self.name, f"fmi2GetInteger({name})", 3, self.time, list(self.log)) from None
        if self.error_logged:
            self.fail(f"fmi2GetInteger({name})", 3)
        return value

    def enter_init(self, t0: float) -> None:
        self.time = t0
        self._call("fmi2SetupExperiment", fmi2False, 0.0, t0, fmi2False, 0.0)
        self._call("fmi2EnterInitializationMode")

    def exit_init(self) -> None:
        self._call("fmi2ExitInitializationMode")

    def do_step(self, t: float, h: float) -> None:
        self.time = t
        self._call("fmi2DoStep", ctypes.c_double(t), ctypes.c_double(h), fmi2True)

    def reset(self) -> None:
        self._call("fmi2Reset")
        self.time = None

    def terminate(self) -> None:
        self._call("fmi2Terminate")

    def port(self, vrs: np.ndarray) -> RealPort:
        return RealPort(self, vrs)

    # --- FMU state (rollback for iterative coupling) ------------------------------------
    @property
    def can_get_and_set_state(self) -> bool:
        cs = self.interface.model_description.coSimulation
        return bool(getattr(cs, "canGetAndSetFMUstate", False))

    def get_state(self):
        """A new FMU state handle (free it with ``free_state``)."""
        state = ctypes.c_void_p()
        self._call("fmi2GetFMUstate", ctypes.byref(state))
        return state

    def set_state(self, state) -> None:
        self._call("fmi2SetFMUstate", state)

    def free_state(self, state) -> None:
        self._call("fmi2FreeFMUstate", ctypes.byref(state))
