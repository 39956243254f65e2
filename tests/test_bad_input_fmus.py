"""The bad-input corpus, integration tier (issue 12): FMU archives that are not whole, data
files read inside the FMUs, and signals through the FMU master.

As in test_bad_input.py every case asserts the exit code, the one stderr line and what it
names, and that nothing is left on disk (a fresh TMPDIR: no extracted FMU stays behind).
An FMU archive is checked before anything is loaded (`cosim.system.check_fmu_archive`);
before that check, a pythonfmu FMU without its slave module segfaulted at instantiate.
"""

from __future__ import annotations

import json
import signal
import zipfile
from fnmatch import fnmatch
from pathlib import Path

import pytest

from badinput import (
    assert_component_rejects,
    in_process,
    long_scenario_text,
    one_line,
    scenario_text,
    signal_at_tick_env,
    start,
    subprocess_run,
    wait_for,
    with_fmus,
)

pytestmark = pytest.mark.integration


def _slave(fmu: Path) -> str:
    with zipfile.ZipFile(fmu) as zf:
        return zf.read("resources/slavemodule.txt").decode().strip()


def rewrite(src: Path, dst: Path, drop=(), replace=None) -> Path:
    """A copy of the FMU `src` without the members matching `drop` (fnmatch patterns),
    with `replace` {name: bytes} instead of their contents."""
    replace = replace or {}
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            if any(fnmatch(item.filename, p) for p in drop):
                continue
            zout.writestr(item, replace.get(item.filename, zin.read(item.filename)))
    return dst


def _foreign_machine(src: Path, dst: Path) -> Path:
    """The linux64 binary with its ELF machine set to aarch64 (183)."""
    name = f"binaries/linux64/{src.stem}.so"
    with zipfile.ZipFile(src) as zf:
        data = bytearray(zf.read(name))
    assert data[:4] == b"\x7fELF" and data[18:20] != (183).to_bytes(2, "little")
    data[18:20] = (183).to_bytes(2, "little")
    return rewrite(src, dst, replace={name: bytes(data)})


def _broken(case: str, src: Path, dst: Path) -> Path:
    module = _slave(src)
    vendor = module.removesuffix("_slave")
    binary = f"binaries/linux64/{src.stem}.so"
    if case == "not_a_zip":
        dst.write_text("this is not a zip archive\n")
        return dst
    return {
        "no_slave_module": lambda: rewrite(src, dst, drop=(f"resources/{module}.py",
                                                           "resources/__pycache__/*")),
        "no_resources": lambda: rewrite(src, dst, drop=("resources/*",)),
        "no_slavemodule_txt": lambda: rewrite(src, dst, drop=("resources/slavemodule.txt",)),
        "no_vendored_package": lambda: rewrite(src, dst, drop=(f"resources/{vendor}/*",)),
        "slave_not_python": lambda: rewrite(src, dst, drop=("resources/__pycache__/*",),
                                            replace={f"resources/{module}.py": b"def (\n"}),
        "no_linux_binary": lambda: rewrite(src, dst, drop=("binaries/linux64/*",)),
        "binary_not_elf": lambda: rewrite(src, dst, replace={binary: b"MZ not an ELF file"}),
        "binary_other_machine": lambda: _foreign_machine(src, dst),
        "no_model_description": lambda: rewrite(src, dst, drop=("modelDescription.xml",)),
    }[case]()


ARCHIVES = {
    "no_slave_module": "resources/mavigc_mavplant_",  # + "..._slave.py ... is missing"
    "no_resources": "resources/slavemodule.txt is missing",
    "no_slavemodule_txt": "resources/slavemodule.txt is missing",
    "no_vendored_package": "which is neither in resources/ nor installed",
    "slave_not_python": "is not valid Python (line 1)",
    "no_linux_binary": "no binary for this platform (binaries/linux64/MavPlant.so is missing; "
                       "it has binaries for win64 only)",
    "binary_not_elf": "binaries/linux64/MavPlant.so is not a shared library (no ELF header)",
    "binary_other_machine": "is built for another machine (ELF class 2, machine 183",
    "not_a_zip": "not an FMU (not a zip archive)",
    "no_model_description": "not an FMU (no modelDescription.xml in the archive)",
}


@pytest.mark.parametrize("case", sorted(ARCHIVES))
def test_fmu_archive_that_is_not_whole(case, fmus, box, capsys):
    bad = _broken(case, fmus["plant"], box.inp / "MavPlant.fmu")
    path = box.file("s.toml", with_fmus(scenario_text(), {**fmus, "plant": bad}))
    box.snapshot()
    out = box.root / "out"
    code, err, _ = in_process(["run", path, "--quiet", "--out", out], capsys)
    assert code == 2
    one_line(err, f"mav-igc run: error: {path}: key 'plant.fmu': {bad}: ", ARCHIVES[case])
    box.assert_clean(out)


def test_missing_slave_module_is_one_line_not_a_segfault(fmus, box):
    """The case that crashed the process (pythonfmu 0.7.0 segfaults at fmi2Instantiate when
    the slave script is gone), end to end in its own process, for the controller's FMU."""
    bad = _broken("no_slave_module", fmus["controller"], box.inp / "IgcController.fmu")
    path = box.file("s.toml", with_fmus(scenario_text(), {**fmus, "controller": bad}))
    box.snapshot()
    out = box.root / "out"
    code, err, _ = subprocess_run(["run", path, "--quiet", "--out", out], box)
    assert code == 2, err
    one_line(err, f"{path}: key 'controller.fmu': {bad}: the Python slave module resources/"
             "mavigc_igccontroller_", "named by resources/slavemodule.txt is missing")
    box.assert_clean(out)


def test_bad_data_file_read_inside_the_fmu(fmus, box, capsys, monkeypatch):
    """The plant FMU reads the data file the scenario names: its refusal is one line
    naming the component, the file and what is wrong (fmi2Error with the text in the
    FMU's log), exit 2, no result folder."""
    data = box.file("p.toml", b"[aero]\nCL0 = { value = 0.1, unit = \"1\", source = \"\xff\" }\n")
    text = with_fmus(scenario_text(), fmus).replace(
        "[plant.parameters]\n", f"[plant.parameters]\nparam_file = '{data}'\n", 1)
    assert_component_rejects(box, capsys, text, "plant", "plant.parameters.param_file",
                             f"{data}: plant data file is not UTF-8 text (byte 0xff",
                             monkeypatch=monkeypatch)


# ---- signals through the FMU master --------------------------------------------------------

def _extracted(box) -> int:
    return sum(1 for p in box.tmp.iterdir() if p.is_dir())


def _interrupt_run(fmus, box, signals):
    """`mav-igc run` on an hour-long mission through the FMUs, signalled by itself at its
    50th read of the executor's interrupt flag (once a tick, or once a chunk of ticks in
    the C loop), then (a second signal) at the next read: in the middle of the run
    whatever the load (it was "1 s after the FMUs were extracted", which on a loaded
    machine came before the first step)."""
    path = box.file("long.toml", long_scenario_text(fmus=fmus))
    box.snapshot()
    out = box.root / "out"
    plan = [(50 + j, s) for j, s in enumerate(signals)]
    proc = start(["run", path, "--quiet", "--out", out], box, signal_at_tick_env(box, *plan))
    _, err = proc.communicate(timeout=900)
    return proc.returncode, err.strip().splitlines(), out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_fmu_run_interrupted_writes_its_partial_result(sig, fmus, box):
    """Ctrl-C used to land inside an FMU call (pythonfmu runs the FMU's Python in our
    interpreter) and end as an FMU Fatal with a multi-line reason; SIGTERM lost the run and
    left the extracted FMUs in TMPDIR. Now: the next step boundary, status "interrupted",
    the rows so far, TMPDIR empty, exit 130 / 143."""
    code, err, out = _interrupt_run(fmus, box, [sig])
    assert code == 128 + sig, err
    name = signal.Signals(sig).name
    line = one_line(err, f"mav-igc run: interrupted by {name} at t=", f"written to {out}")
    summary = json.loads((out / "summary.json").read_text())
    t = summary["sim_time_s"]
    assert summary["status"] == "interrupted" and "Fatal" not in summary["reason"]
    # the 50th read of the flag: tick 49 of the Python loop, chunk 49 of the C loop (512
    # ticks each): somewhere in the middle, never at the start or the end
    assert 0.0 < t < 3600.0 and f"t={t:g} s" in line
    rows = (out / "timeseries.csv").read_text().splitlines()
    assert len(rows) == 1 + round(t / 0.02) + 1
    assert sorted(box.tmp.iterdir()) == [] and sorted(box.work.iterdir()) == []


def test_second_ctrl_c_stops_at_once_and_leaves_nothing_half_written(fmus, box):
    """Two Ctrl-C: the second raises wherever the program is (in an FMU, while writing);
    exit 130, no extracted FMU left, and the result folder is whole (a summary.json
    saying "interrupted") or absent, never a partial one."""
    code, err, out = _interrupt_run(fmus, box, [signal.SIGINT, signal.SIGINT])
    assert code == 130, err
    one_line(err, "interrupted by SIGINT")
    if out.exists():
        assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"
    assert not [p for p in box.root.iterdir() if p.name.startswith(".out.")]
    assert sorted(box.tmp.iterdir()) == [] and sorted(box.work.iterdir()) == []


def test_fmu_campaign_interrupted_leaves_no_extracted_fmus(fmus, box):
    """A campaign flying through the FMUs (runner "fmu"), SIGTERM while its helper has
    FMUs extracted: exit 143, the helper killed, its TMPDIR (with the FMUs) removed."""
    scen = box.file("long.toml", long_scenario_text(fmus=fmus))
    camp = box.file("c.toml", f'name = "c"\nscenarios = ["{scen}"]\nruns = 2\nseed = 3\n'
                              'runner = "fmu"\n')
    box.snapshot()
    out = box.root / "out"
    proc = start(["campaign", camp, "--out", out, "--workers", "1", "--no-plots", "--quiet"],
                 box)

    def fmus_extracted():
        helpers = [p for p in box.tmp.iterdir() if p.name.startswith("mav-igc-helper-")]
        return any(sum(1 for q in h.iterdir() if q.is_dir()) >= 3 for h in helpers)

    wait_for(lambda: fmus_extracted() or proc.poll() is not None, what="the helper's FMUs")
    proc.send_signal(signal.SIGTERM)  # extracting or flying: either way nothing may stay
    _, err = proc.communicate(timeout=900)
    assert proc.returncode == 143, err
    one_line(err.strip().splitlines(), "mav-igc campaign: interrupted by SIGTERM; 0 of 2 runs",
             "--resume completes it")
    assert sorted(box.tmp.iterdir()) == [] and sorted(box.work.iterdir()) == []
