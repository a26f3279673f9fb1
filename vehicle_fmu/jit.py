"""Optional numba kernels of the vehicle models: loading, and an on-disk cache that survives
FMU extraction (issue 23).

numba compiles a kernel module the first time its functions run (seconds) and, with
``cache=True``, keeps the machine code on disk. Its cache is found by the SOURCE FILE'S PATH;
inside an FMU that path is a new temporary folder per extraction (every crossing), so the
cache would never be found again. :func:`load_kernels` therefore copies the kernel module
(which imports nothing but numpy, numba and math) to a folder named by its content hash,
``$TTBI_NUMBA_CACHE_DIR`` or ``$XDG_CACHE_HOME/ttbi/numba`` (default ``~/.cache/ttbi/numba``),
and imports it from there: numba's cache sits in that folder's ``__pycache__`` (or under
``$NUMBA_CACHE_DIR`` if set) and is valid for every extraction of an FMU with the same
kernel source. The cache holds compiled code only, no results (numba checks the source's
hash and its own version itself).

Without numba (not installed, ``TTBI_NUMBA=0``, or a kernel that fails to compile) the models
run their numpy code; the kernels give the same numbers, bit for bit where numpy's cbrt, sin,
cos, hypot are the C library's (CPUs without AVX-512) and to round-off otherwise
(``vehicle_fmu/ice3/kernels.py``), so results do not depend on it.
"""
from __future__ import annotations

import functools
import hashlib
import importlib.util
import logging
import os
import sys
import tempfile
from pathlib import Path
from types import ModuleType

log = logging.getLogger(__name__)

DISABLE_ENV = "TTBI_NUMBA"            # "0": numpy only
CACHE_ENV = "TTBI_NUMBA_CACHE_DIR"    # where the kernel copies and numba's cache live


def enabled() -> bool:
    """numba kernels wanted (``TTBI_NUMBA`` is not "0") and numba importable."""
    if os.environ.get(DISABLE_ENV, "1").strip() == "0":
        return False
    return importlib.util.find_spec("numba") is not None


def cache_dir() -> Path:
    """Folder of the kernel copies (``$TTBI_NUMBA_CACHE_DIR``, else the user's cache folder)."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env)
    root = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(root) / "ttbi" / "numba"


def stable_copy(source: Path, data: bytes, name: str) -> Path:
    """``source``'s bytes at ``cache_dir()/name.py`` (written atomically if missing); the
    source itself if that folder cannot be written (numba then compiles in each process)."""
    folder = cache_dir()
    target = folder / f"{name}.py"
    try:
        if target.exists() and target.read_bytes() == data:
            return target
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o644)      # mkstemp's 0600 would hide it from other users of the folder
        os.replace(tmp, target)   # concurrent writers (Dask workers) write the same bytes
        return target
    except OSError as exc:
        log.info("numba kernel cache folder %s not writable (%s): compiling per process", folder, exc)
        return source


def load_kernels(source: str, data: bytes | None = None) -> ModuleType | None:
    """The kernel module at path ``source`` imported from its stable copy (module doc), or
    None when numba is off or missing. Compilation happens later, at the first call.

    data : the source's bytes, read by the caller when its own module was imported. Inside an
    FMU the package is imported from the first extraction folder and stays in sys.modules
    for later instances of the same FMU, while that folder is removed when its instance is
    freed; a path read at call time would then be gone."""
    return _load(str(source), data) if enabled() else None


@functools.cache
def _load(source: str, data: bytes | None) -> ModuleType | None:
    path = Path(source)
    data = path.read_bytes() if data is None else data
    name = f"ttbi_{path.stem}_{hashlib.sha256(data).hexdigest()[:16]}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, stable_copy(path, data, name))
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # noqa: BLE001 - numba broken or incompatible: numpy path
        del sys.modules[name]
        log.warning("numba kernels %s not loaded (%s: %s): numpy path", path.name,
                    type(exc).__name__, exc)
        return None
    return module


__all__ = ["load_kernels", "stable_copy", "enabled", "cache_dir", "DISABLE_ENV", "CACHE_ENV"]
