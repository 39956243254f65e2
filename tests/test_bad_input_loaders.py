"""The bad-input corpus for the controller's and the supervisor's loaders (issue 12): a gain
file or a supervisor data file that is not UTF-8, is a folder or has a non-numeric field,
and `design --seed` beyond what scipy takes. One line naming the file and the key (exit 2),
nothing left on disk (tests/badinput.py). The loaders read through `mavigc.fmi.datafile`.
"""

from __future__ import annotations

import json

import pytest

from badinput import (
    ROOT,
    assert_component_rejects,
    in_process,
    one_line,
    scenario_text,
    with_fmus,
)

GAIN = json.loads((ROOT / "src/mavigc/components/igc/data/igc_gain.json").read_text())
GAIN_FILES = {
    "not_utf8": (b'{"format": "mav-igc-gain/1", "note": "\xff"}',
                 ["gain file is not UTF-8", "offset 38"]),
    "folder": (None, ["key 'controller.gain_file'", "is a folder", "expected a file"]),
    "non_numeric_sample_period": (json.dumps({**GAIN, "sample_period": "fast"}),
                                  ["'sample_period' must be a positive number"]),
    "non_numeric_table": (json.dumps({**GAIN, "limits": 3}), ["'u_min'"]),
    "bad_json": (b'{"format": ', ["gain file is not valid JSON", "line 1"]),
}


@pytest.mark.parametrize("case", sorted(GAIN_FILES))
def test_bad_gain_file_named_by_a_scenario(case, box, capsys):
    """--direct: the controller's stepper reads the file (the FMU's reads it the same way,
    test_bad_input_fmus.py)."""
    content, fragments = GAIN_FILES[case]
    gain = box.folder("g.json") if content is None else box.file("g.json", content)
    text = scenario_text().replace('# gain_file = ""', f"gain_file = '{gain}'")
    path = box.file("s.toml", text)
    box.snapshot()
    out = box.root / "out"
    code, err, _ = in_process(["run", path, "--direct", "--quiet", "--out", out], capsys)
    assert code == 2
    one_line(err, str(path), str(gain), *fragments)
    box.assert_clean(out)


def test_bad_gain_file_for_modes(box, capsys):
    gain = box.file("g.json", GAIN_FILES["not_utf8"][0])
    box.snapshot()
    code, err, out = in_process(["modes", "--closed-loop", "--gain-file", gain], capsys)
    assert code == 2 and out == ""
    one_line(err, "mav-igc modes: error:", str(gain), "gain file is not UTF-8")
    box.assert_clean()


SUPERVISOR = (ROOT / "src/mavigc/components/supervisor/data/supervisor.toml").read_text()
SUPERVISOR_FILES = {
    "not_utf8": (b"\xfe" + SUPERVISOR.encode(), ["supervisor data file is not UTF-8",
                                                  "offset 0"]),
    "folder": (None, ["supervisor data file is a folder"]),
    "non_numeric": (SUPERVISOR.replace("[missed_margin]\nvalue = 2.0",
                                       "[missed_margin]\nvalue = 'two'", 1),
                    ["key 'missed_margin': value must be a number, got 'two'"]),
}


@pytest.mark.parametrize("case", sorted(SUPERVISOR_FILES))
def test_bad_supervisor_data_file(case, box):
    """The supervisor's loader (the FMU and the in-process stepper use it): one line
    naming the file and the key, an InputError (exit 2 at the CLI, fmi2Error in the FMU)."""
    from mavigc.components.supervisor.params import load_params
    from mavigc.fmi.errors import InputError

    content, fragments = SUPERVISOR_FILES[case]
    assert "[missed_margin]\nvalue = 2.0" in SUPERVISOR  # the case edits what is there
    path = box.folder("sup.toml") if content is None else box.file("sup.toml", content)
    box.snapshot()
    with pytest.raises(InputError) as info:
        load_params(path)
    one_line(str(info.value).splitlines(), str(path), *fragments)
    box.assert_clean()


@pytest.mark.parametrize("argv, fragments", [
    (["design", "--seed", "4294967296"], ["--seed must be in [0, 4294967295], got 4294967296"]),
    (["design", "--seed", "1.5"], ["--seed must be an integer, got '1.5'"]),
], ids=["seed_too_big", "seed_not_integer"])
def test_design_seed_scipy_cannot_take_is_refused_at_once(argv, fragments, box, capsys,
                                                          monkeypatch):
    """scipy takes seeds < 2^32 only: refused by the option's parser before any GA work
    (which took 3.5 minutes before failing with a traceback)."""

    import mavigc.components.igc.designer

    def no_design(*a, **k):
        raise AssertionError("the design ran with a seed it cannot take")

    monkeypatch.setattr(mavigc.components.igc.designer, "design_igc_robust", no_design)
    box.snapshot()
    code, err, out = in_process(argv, capsys)
    assert code == 2 and out == ""
    one_line(err, "mav-igc design: error: argument --seed: ", *fragments)
    box.assert_clean()


@pytest.mark.integration
def test_bad_gain_file_read_inside_the_fmu(fmus, box, capsys, monkeypatch):
    """The controller FMU reads the gain file the scenario names: one line naming the
    component and the file (fmi2Error with the text in the FMU log), exit 2."""
    gain = box.file("g.json", b'{"format": "mav-igc-gain/1", "note": "\xff"}')
    text = with_fmus(scenario_text(), fmus).replace('# gain_file = ""', f"gain_file = '{gain}'")
    assert_component_rejects(box, capsys, text, "controller", "controller.gain_file",
                             f"{gain}: gain file is not UTF-8 text", monkeypatch=monkeypatch)
