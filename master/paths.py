"""Where the project's own files are: the checkout (or installed tree) and its folders."""
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FMU_DIR = ROOT / "fmus"               # built FMUs (``ttbi build-fmus``)
SCENARIO_DIR = ROOT / "scenarios"     # shipped scenario files
