"""The build-info file that travels inside each of our FMUs (``resources/ttbi_build.json``:
slot counts, options and a hash of every source file), so that a rebuild happens only when a
source or a build option changed."""
from __future__ import annotations

import json
import zipfile
from pathlib import Path

BUILD_INFO = "ttbi_build.json"


def built_info(fmu: Path) -> dict | None:
    try:
        with zipfile.ZipFile(fmu) as z:
            return json.loads(z.read(f"resources/{BUILD_INFO}"))
    except (OSError, KeyError, zipfile.BadZipFile, json.JSONDecodeError):
        return None
