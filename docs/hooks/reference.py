"""MkDocs hook: the generated pages of the site.

A page holds a marker line ``<!-- generated: NAME -->`` that :func:`on_page_markdown` replaces:

* ``scenario-reference``: one table per scenario section, made from the field metadata of the
  dataclasses in :mod:`master.scenario.spec` (every key: type, default, unit, allowed values,
  meaning), by :func:`scenario_reference_markdown`;
* ``command-reference``: every ``ttbi`` subcommand and flag, read from the argparse parser of
  :mod:`master.cli`, by :func:`command_reference_markdown`;
* ``changelog``: the repository's ``CHANGELOG.md`` (outside ``docs/``).

Nothing is written into ``docs/``, so ``mkdocs serve`` does not rebuild in a loop. The functions
are plain and importable (``tests/test_docs.py`` calls them).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:  # a checkout without `pip install -e .`
    sys.path.insert(0, str(ROOT))

MARKER = re.compile(r"^<!-- generated: ([a-z-]+) -->$", re.M)

# (TOML section, spec class name, what the section is for)
SECTIONS = (
    ("run", "RunSpec", "time stepping, coupling scheme and output of one crossing"),
    ("vehicle", "VehicleSpec", "the vehicle FMU and its parameters"),
    ("bridge", "BridgeSpec", "the bridge–track FMU and its parameters"),
    ("irregularity", "IrregularitySpec", "the track irregularity the master adds at every wheel"),
    ("deformation", "DeformationSpec", "deterministic rail deformation: creep camber and "
                                       "residual seismic pier displacement (paper Eq. 29)"),
    ("study", "StudySpec", "`ttbi study`: NPEM or Monte Carlo over the KLE variables"),
    ("sweep", "SweepSpec", "`ttbi sweep`: the paper's parameter sweeps (Figs. 9–11)"),
    ("aftershock", "AftershockSpec", "ground motion at the supports while the train runs"),
)


def spec_classes() -> list[tuple[str, type]]:
    """(section, dataclass) of every scenario section, in the reference's order."""
    from master.scenario import spec
    return [(section, getattr(spec, name)) for section, name, _ in SECTIONS]


def default_value(f: dataclasses.Field):
    """The field's default (a ``default_factory`` is called)."""
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return f.default


def format_default(value) -> str:
    """A default as TOML would spell it (``unset`` for None, which TOML cannot write)."""
    if value is None:
        return "unset"
    return json.dumps(value, ensure_ascii=False)


def _cell(text: str) -> str:
    """Text for a markdown table cell: pipes escaped, and < > outside code spans."""
    parts = str(text).replace("\n", " ").split("`")
    for i in range(0, len(parts), 2):
        parts[i] = parts[i].replace("<", "&lt;").replace(">", "&gt;")
    return "`".join(parts).replace("|", "\\|")


def _values(values) -> str:
    if not values:
        return ""
    return ", ".join(f"`{format_default(v)}`" for v in values)


def section_table(cls) -> str:
    """The markdown table of one spec dataclass: a row per field."""
    rows = ["| key | type | default | unit | allowed values | meaning |",
            "|---|---|---|---|---|---|"]
    for f in dataclasses.fields(cls):
        meta = f.metadata
        if "doc" not in meta:
            raise ValueError(f"{cls.__name__}.{f.name} has no doc: make it with master.scenario.spec.key")
        rows.append("| " + " | ".join([
            f"`{f.name}`", f"`{f.type}`", f"`{format_default(default_value(f))}`",
            _cell(meta.get("unit", "")), _values(meta.get("values")), _cell(meta["doc"])]) + " |")
    return "\n".join(rows)


def scenario_reference_markdown() -> str:
    """Every section and key of a scenario file, generated from master.scenario.spec."""
    parts = []
    for (section, cls), (_, _, what) in zip(spec_classes(), SECTIONS):
        parts.append(f"## `[{section}]`\n\n{what[0].upper()}{what[1:]} (`{cls.__module__}.{cls.__name__}`).\n\n"
                     f"{section_table(cls)}\n")
    return "\n".join(parts)


class _Captured(Exception):
    pass


def ttbi_parser() -> argparse.ArgumentParser:
    """The argparse parser that ``master.cli.main`` builds (caught before it parses)."""
    from master import cli

    def capture(self, *args, **kwargs):
        raise _Captured(self)

    original = argparse.ArgumentParser.parse_args
    argparse.ArgumentParser.parse_args = capture
    try:
        cli.main([])
    except _Captured as exc:
        return exc.args[0]
    finally:
        argparse.ArgumentParser.parse_args = original
    raise RuntimeError("master.cli.main did not call parse_args")


def _arg_name(a: argparse.Action) -> str:
    if a.option_strings:
        names = ", ".join(a.option_strings)
        if a.nargs == 0:
            return f"`{names}`"
        meta = a.metavar or (("{" + ",".join(a.choices) + "}") if a.choices else a.dest.upper())
        return f"`{names} {meta}`"
    return f"`{a.metavar or a.dest.upper()}`" + (" (optional)" if a.nargs == "?" else "")


def _arg_default(a: argparse.Action) -> str:
    d = a.default
    if d is None or d is argparse.SUPPRESS or a.nargs == 0 or d == "":
        return ""
    text = str(d).replace(str(ROOT), "<repo>")
    return f"`{text}`"


def command_reference_markdown() -> str:
    """Every ``ttbi`` subcommand with its synopsis and a table of its arguments."""
    parser = ttbi_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {c.dest: c.help for c in sub._choices_actions}
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "100"   # a stable usage line
    parts = []
    try:
        for name, p in sub.choices.items():
            usage = p.format_usage().removeprefix("usage: ").strip()
            usage = usage.replace(str(ROOT), "<repo>")
            rows = ["| argument | default | meaning |", "|---|---|---|"]
            for a in p._actions:
                if isinstance(a, argparse._HelpAction):
                    continue
                meaning = a.help or ""
                if a.choices and a.option_strings:
                    meaning = (meaning + " " if meaning else "") + "(one of " + ", ".join(
                        f"`{c}`" for c in a.choices) + ")"
                if isinstance(a, argparse._AppendAction) and "repeatable" not in meaning:
                    meaning += " (repeatable)"
                rows.append(f"| {_arg_name(a)} | {_arg_default(a)} | {_cell(meaning)} |")
            parts.append(f"## `ttbi {name}`\n\n{_cell(helps.get(name) or '')}\n\n"
                         f"```text\n{usage}\n```\n\n" + "\n".join(rows) + "\n")
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old
    return "\n".join(parts)


def changelog_markdown() -> str:
    """CHANGELOG.md of the repository without its title line."""
    text = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    return re.sub(r"\A# [^\n]*\n", "", text)


GENERATORS = {"scenario-reference": scenario_reference_markdown,
              "command-reference": command_reference_markdown,
              "changelog": changelog_markdown}


def on_page_markdown(markdown: str, page=None, config=None, files=None, **kwargs) -> str:
    def replace(m):
        try:
            gen = GENERATORS[m.group(1)]
        except KeyError:
            raise ValueError(f"unknown generated block {m.group(1)!r} "
                             f"(known: {', '.join(GENERATORS)})") from None
        return gen()
    return MARKER.sub(replace, markdown)


def _summary(path: Path) -> str:
    import ast
    try:
        doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    except SyntaxError:
        return ""
    para = " ".join(doc.split("\n\n")[0].split())
    m = re.match(r"(.+?[.:])(\s|$)", para)
    return (m.group(1) if m else para).rstrip(":.")


def module_tree_markdown() -> str:
    """A table per package of master/, vehicle_fmu/, bridge_fmu/: module and its summary."""
    parts = []
    for top in ("master", "vehicle_fmu", "bridge_fmu"):
        dirs = sorted({p.parent for p in (ROOT / top).rglob("*.py")})
        for d in dirs:
            rel = d.relative_to(ROOT).as_posix()
            rows = ["| module | what |", "|---|---|"]
            for f in sorted(d.glob("*.py")):
                rows.append(f"| `{f.name}` | {_cell(_summary(f).replace('``', '`'))} |")
            parts.append(f"### `{rel}/`\n\n" + "\n".join(rows) + "\n")
    return "\n".join(parts)


GENERATORS["module-tree"] = module_tree_markdown
