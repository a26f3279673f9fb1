"""``master.fmi.validate`` (``ttbi validate-fmu``) on broken and good FMUs (issue 18, item 5):
each file gives its problem line and exit code, never a traceback, and leaves no folder in
the temporary directory (the parent's ``tempfile.tempdir`` and the child's ``TMPDIR`` both
point at a fresh folder that must be empty afterwards)."""
import os
import subprocess
import sys
import zipfile

import pytest

from master.errors import TtbiError
from master.fmi.contract import check_vehicle
from master.fmi.instance import FmuInstance
from master.fmi.validate import exit_code, report_lines, validate

BINARY = "binaries/linux64/TtbiVehicle.so"


@pytest.fixture
def tmp(own_tmpdir):
    """The test's own temporary folder (conftest.own_tmpdir) for this process and its
    children; it must be empty when the test ends."""
    yield own_tmpdir
    assert sorted(p.name for p in own_tmpdir.iterdir()) == []


def _doctor(src, dst, edit):
    """Copy the FMU ``src`` to ``dst`` with ``edit(name, data) -> data | None`` (None drops it)."""
    with zipfile.ZipFile(src) as zi, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zo:
        for item in zi.infolist():
            data = edit(item.filename, zi.read(item.filename))
            if data is not None:
                zo.writestr(item, data)
    return dst


@pytest.fixture(scope="module")
def broken(fmus, tmp_path_factory):
    """Doctored copies of vehicle.fmu by case name."""
    d = tmp_path_factory.mktemp("broken")
    src = fmus["vehicle"]
    data = src.read_bytes()
    with zipfile.ZipFile(src) as z:      # the slave's entry module, named by the build
        slave = f"resources/{z.read('resources/slavemodule.txt').decode().strip().removesuffix('.py')}.py"
    (d / "truncated.fmu").write_bytes(data[: len(data) // 2])

    def append(code):
        return lambda n, b: b + code if n == slave else b
    edits = {
        "junk_binary": lambda n, b: b"junk, not a shared library " * 100 if n == BINARY else b,
        "import_error": append(b'\nraise RuntimeError("corrupted slave source")\n'),
        "segfault": append(b"\nimport ctypes\nctypes.string_at(0)\n"),
        "hang": append(b"\nimport time\ntime.sleep(600)\n"),
        "no_linux_binary": lambda n, b: None if n.startswith("binaries/linux64/") else b,
        "no_state": lambda n, b: b.replace(b'canGetAndSetFMUstate="true"', b'canGetAndSetFMUstate="false"')
        if n == "modelDescription.xml" else b,
        "bad_xml": lambda n, b: b[:500] if n == "modelDescription.xml" else b,
        "no_description": lambda n, b: None if n == "modelDescription.xml" else b,
    }
    out = {name: _doctor(src, d / f"{name}.fmu", edit) for name, edit in edits.items()}
    out["truncated"] = d / "truncated.fmu"
    return out


def _check(report, expected: str, code: int):
    lines = report_lines(report)
    text = "\n".join(lines)
    assert "Traceback" not in text
    assert any(expected in line for line in lines), text
    assert exit_code(report) == code, text
    assert ("problem(s)" in lines[-1]) == (code == 1), text
    return text


# --- files that are not FMUs (no FMU build needed) ----------------------------------------
def test_a_random_file(tmp, tmp_path):
    f = tmp_path / "random.fmu"
    f.write_bytes(os.urandom(4096))
    _check(validate(f), "error: not a readable zip archive", 1)


def test_an_empty_zip(tmp, tmp_path):
    f = tmp_path / "empty.fmu"
    zipfile.ZipFile(f, "w").close()
    _check(validate(f), "error: the zip archive is empty (no modelDescription.xml)", 1)


def test_a_missing_path(tmp, tmp_path):
    _check(validate(tmp_path / "nope.fmu"), "error: cannot read the file: No such file or directory", 1)
    _check(validate(tmp_path), "error: is a folder, not an FMU file", 1)


# --- broken copies of our vehicle ---------------------------------------------------------
@pytest.mark.fmu
@pytest.mark.parametrize("case, expected", [
    ("truncated", "error: not a readable zip archive"),
    ("no_description", "error: no modelDescription.xml at the top of the archive"),
    ("bad_xml", "error: modelDescription.xml cannot be read"),
    ("no_linux_binary", "error: no binary for this platform (linux64): "
                        "binaries/linux64/TtbiVehicle.so is missing; binaries for: win64"),
    ("junk_binary", "error: cannot load the FMU: binaries/linux64/TtbiVehicle.so: invalid ELF header"),
    ("import_error", "error: fmi2Instantiate returned Error: the FMU's Python code raised "
                     "RuntimeError('corrupted slave source')"),
    ("segfault", "error: the FMU crashed the process during fmi2Instantiate (SIGSEGV)"),
])
def test_a_broken_vehicle(broken, tmp, case, expected):
    _check(validate(broken[case]), expected, 1)


@pytest.mark.fmu
def test_a_hanging_fmu_is_stopped_after_the_timeout(broken, tmp):
    _check(validate(broken["hang"], timeout=5.0), "error: no answer within 5 s during ", 1)


@pytest.mark.fmu
def test_static_does_not_load_the_binary(broken, tmp):
    text = _check(validate(broken["junk_binary"], static=True), "static check: the binary was not loaded", 0)
    assert "meets interface ttbi-1" in text


@pytest.mark.fmu
def test_no_fmu_state_is_a_warning(broken, tmp):
    report = validate(broken["no_state"], static=True)
    assert report.warnings and "canGetAndSetFMUstate" in report.warnings[0]
    _check(report, "warning: does not declare canGetAndSetFMUstate: the default coupling (iqn-ils", 0)


# --- our FMUs -----------------------------------------------------------------------------
@pytest.mark.fmu
@pytest.mark.parametrize("role, groups", [("vehicle", "64 car slots"), ("bridge", "10 span slots")])
def test_our_fmus_pass(fmus, tmp, role, groups):
    report = validate(fmus[role])
    text = _check(report, f"{role} FMU meets interface ttbi-1 (128 wheel slots, {groups})", 0)
    assert "initialised and stepped 5 x 0.001 s, state saved and restored" in text
    assert report.problems == [] and report.warnings == []


@pytest.mark.fmu
def test_the_command_line_entry_prints_no_traceback(broken, tmp, tmp_path):
    junk = tmp_path / "junk.fmu"
    junk.write_bytes(b"not a zip")
    proc = subprocess.run([sys.executable, "-m", "master.fmi.validate", str(junk),
                           str(broken["import_error"])], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1
    assert "Traceback" not in proc.stdout + proc.stderr
    assert "not a readable zip archive" in proc.stdout
    assert "RuntimeError('corrupted slave source')" in proc.stdout


# --- the instance boundary ----------------------------------------------------------------
@pytest.mark.fmu
def test_a_binary_that_does_not_load_leaves_no_folder(broken, tmp):
    iface = check_vehicle(broken["junk_binary"])
    cwd = os.getcwd()
    with pytest.raises(TtbiError) as info:
        FmuInstance(iface)
    assert os.getcwd() == cwd    # fmpy leaves the process in binaries/linux64 when dlopen fails
    msg = str(info.value)
    assert "junk_binary.fmu: cannot load the FMU: binaries/linux64/TtbiVehicle.so: invalid ELF header" in msg
    assert info.value.__cause__ is None and info.value.__suppress_context__
    assert str(tmp) not in msg   # the removed folder is not named


_FAILED_INSTANTIATE = """
import sys
from master.errors import FMUCallError
from master.fmi.contract import check_vehicle
from master.fmi.instance import FmuInstance
f = FmuInstance(check_vehicle(sys.argv[1]))
try:
    f.instantiate()
except FMUCallError as exc:
    print("refused:", "fmi2Instantiate returned Error" in str(exc))
finally:
    f.close()
print("folder gone:", f.unzipdir is None)
"""


@pytest.mark.fmu
def test_a_failed_instantiate_leaves_no_folder_after_close(broken, tmp):
    """In a child process: a PythonFMU whose Python code raises while it is instantiated is an
    unsafe guest (its failure path crashed the interpreter once), so the parent never loads it."""
    res = subprocess.run([sys.executable, "-c", _FAILED_INSTANTIATE, str(broken["import_error"])],
                         capture_output=True, text=True, timeout=120)
    assert "refused: True" in res.stdout and "folder gone: True" in res.stdout, (res.returncode, res.stdout,
                                                                              res.stderr[-2000:])
