"""The documentation site builds with ``mkdocs build --strict`` and its generated scenario
reference lists every key of every scenario section with its default and unit."""
from __future__ import annotations

import dataclasses
import html
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytest.importorskip("mkdocs")


def _hook():
    spec = importlib.util.spec_from_file_location("ttbi_docs_reference", ROOT / "docs" / "hooks" / "reference.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _default(f: dataclasses.Field):
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return f.default


def test_mkdocs_build_strict(tmp_path):
    site = tmp_path / "site"
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"mkdocs build --strict failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    page = (site / "scenario-reference" / "index.html").read_text(encoding="utf-8")
    text = html.unescape(page)
    for section, cls in _hook().spec_classes():
        assert f"[{section}]" in text, f"section [{section}] missing from the built scenario reference"
        for f in dataclasses.fields(cls):
            assert f"<code>{f.name}</code>" in text, f"[{section}] {f.name} missing from the built page"
    commands = (site / "commands" / "index.html").read_text(encoding="utf-8")
    for name in ("run", "study", "sweep", "build-fmus", "validate-fmu"):
        assert f"ttbi {name}" in html.unescape(commands), f"ttbi {name} missing from the command reference"


def _cells(row: str) -> list[str]:
    """The cells of a markdown table row: split at pipes outside code spans, not at escaped ones."""
    cells, cur, code, prev = [], "", False, ""
    for ch in row.strip().strip("|"):
        if ch == "`":
            code = not code
        if ch == "|" and not code and prev != "\\":
            cells.append(cur.strip())
            cur = ""
        else:
            cur += ch
        prev = ch
    return cells + [cur.strip()]


def test_scenario_reference_lists_every_key():
    hook = _hook()
    markdown = hook.scenario_reference_markdown()
    rows = {}
    section = None
    for line in markdown.splitlines():
        if line.startswith("## "):
            section = line.strip("# `[]")
        elif line.startswith("| `") and section:
            cells = _cells(line)
            rows[(section, cells[0].strip("`"))] = cells
    classes = hook.spec_classes()
    assert len(classes) == 8
    for section, cls in classes:
        for f in dataclasses.fields(cls):
            row = rows.get((section, f.name))
            assert row is not None, f"[{section}] {f.name} has no row in the scenario reference"
            value = _default(f)
            want = "unset" if value is None else json.dumps(value, ensure_ascii=False)
            assert row[2] == f"`{want}`", f"[{section}] {f.name}: default {row[2]!r}, expected `{want}`"
            assert row[3] == f.metadata["unit"].replace("|", "\\|"), \
                f"[{section}] {f.name}: unit {row[3]!r}, expected {f.metadata['unit']!r}"
            assert f.metadata["doc"], f"[{section}] {f.name} has no meaning"
            assert row[1] == f"`{f.type}`", f"[{section}] {f.name}: type {row[1]!r}"
    # the units the comments used to carry
    assert rows[("vehicle", "speed")][3] == "m/s"
    assert rows[("bridge", "girder_E")][3] == "Pa"
    assert rows[("run", "coupling")][4].count("`") == 2 * 8
