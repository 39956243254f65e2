"""Reproducible gains (issue 21): the packaged gain files are what `mav-igc design` makes.

Reference: the design itself, re-run. `mav-igc design` runs on pinned numerics
(`mission.designenv`: OpenBLAS's Haswell kernels, one thread, numpy's dispatch at
x86-64-v3), so the same code, seed and options give the same gains bit for bit on any
x86-64-v3 machine with the recorded library versions. The slow test re-runs the quick
design and compares it with tests/reference/design_quick/ (every key but the timings);
the full design's check is `make design-check` (`mav-igc design --seed 1 --check`).
MAV_IGC_REGENERATE=1 rewrites the stored quick design (review the diff: a change of the
gains changes the flown missions, re-measure them).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from mavigc.mission import designenv
from regen import regenerating

ROOT = Path(__file__).resolve().parents[1]
REF = Path(__file__).resolve().parent / "reference" / "design_quick"
DATA = ROOT / "src" / "mavigc" / "components" / "igc" / "data"


def _args(**kw):
    from mavigc.mission.designcli import add_arguments_design

    p = argparse.ArgumentParser()
    add_arguments_design(p)
    return p.parse_args([a for k, v in kw.items()
                         for a in ([f"--{k.replace('_', '-')}"] if v is True else
                                   [f"--{k.replace('_', '-')}", str(v)])])


def test_canonical_command_names_the_seed_and_the_options_that_change_the_gains():
    assert designenv.canonical_command(_args()) == "mav-igc design --seed 1"
    assert designenv.canonical_command(_args(seed=4, out="x/g.json", quiet=True,
                                             check=True)) == "mav-igc design --seed 4"
    assert designenv.canonical_command(_args(quick=True, outputs="paper")) == \
        "mav-igc design --quick --seed 1 --outputs paper"
    assert designenv.canonical_command(_args(turn_rate=0.5, method="paper")) == \
        "mav-igc design --method paper --seed 1 --turn-rate 0.5"


def test_compare_docs_is_exact_and_leaves_out_only_the_volatile_keys():
    a = {"F": [[1.0, 0.1 + 0.2]], "created": "x", "design_time_s": 3.0,
         "provenance": {"command": "c", "git": "g1", "numerics": {"pinned": True}},
         "x": math.nan}
    b = json.loads(json.dumps(a))
    b.update(created="y", design_time_s=4.0)
    b["provenance"].update(git="g2", numerics={"pinned": False})
    assert designenv.compare_docs(a, b) == []
    b["F"][0][1] = 0.3  # one ulp from 0.1 + 0.2
    assert designenv.compare_docs(a, b) == ["F[0][1]: 0.30000000000000004 (stored) vs 0.3 (new)"]
    b["F"][0][1] = a["F"][0][1]
    b["provenance"]["command"] = "d"
    assert designenv.compare_docs(a, b) == ["provenance.command: 'c' (stored) vs 'd' (new)"]


def test_only_the_design_command_reexecutes_and_only_unpinned(monkeypatch):
    calls = []
    monkeypatch.setattr(designenv.os, "execve", lambda *a: calls.append(a))
    monkeypatch.setattr(designenv, "_cpu_can_pin", lambda: None)
    for k in (*designenv.PINS, "NPY_DISABLE_CPU_FEATURES", designenv.ENV_SWITCH):
        monkeypatch.delenv(k, raising=False)
    designenv.maybe_reexec(["run", "scenarios/straight.toml"], "mavigc.mission.cli")
    assert calls == []
    designenv.maybe_reexec(["-v", "design", "--seed", "2"], "mavigc.mission.cli")
    (exe, argv, env), = calls
    assert argv[1:] == ["-m", "mavigc.mission.cli", "-v", "design", "--seed", "2"]
    assert designenv.is_pinned(env) and env[designenv.ENV_SWITCH] == "reference"
    monkeypatch.setenv(designenv.ENV_SWITCH, "native")
    designenv.maybe_reexec(["design"], "mavigc.mission.cli")
    assert len(calls) == 1
    monkeypatch.delenv(designenv.ENV_SWITCH)
    monkeypatch.setattr(designenv, "_cpu_can_pin", lambda: "not an x86-64 machine (arm64)")
    designenv.maybe_reexec(["design"], "mavigc.mission.cli")
    assert len(calls) == 1


@pytest.mark.parametrize("stem", ["", "_paper_outputs"])
def test_packaged_gains_say_how_they_were_made(stem):
    """Each packaged file records the command, the seed, the code digest and pinned
    numerics (the environment the check compares against)."""
    for kind in ("igc", "rollhold"):
        doc = json.loads((DATA / f"{kind}_gain{stem}.json").read_text())
        prov = doc["provenance"]
        seed = 2 if stem else 1  # --outputs paper: seed 1's candidates fail the screen
        cmd = f"mav-igc design --seed {seed}" + (" --outputs paper" if stem else "")
        assert prov["command"] == cmd and prov["seed"] == doc["seed"] == seed
        assert len(prov["design_code"]["sha256"]) == 64
        assert prov["numerics"]["pinned"] is True
        assert set(prov["numerics"]["openblas_core"].values()) == {"Haswell"}


def _skip_unless_reference_numerics(stored: dict) -> None:
    why = designenv._cpu_can_pin()
    if why:
        pytest.skip(f"the pinned numerics need x86-64 with AVX2/FMA: {why}")
    have = designenv.fingerprint()["versions"]
    want = stored["provenance"]["numerics"]["versions"]
    if have != want:
        pytest.skip(f"library versions {have} differ from the stored design's {want}: "
                    "its round-off path is another (regenerate on purpose)")


@pytest.mark.slow
def test_quick_design_reproduces_its_stored_result(tmp_path):
    """`mav-igc design --quick --seed 1` (the executable, which pins its numerics) gives
    tests/reference/design_quick/ bit for bit: any change of the design code, plant data
    or screen that moves the gains fails here."""
    igc, rh = REF / "igc_gain.json", REF / "rollhold_gain.json"
    cmd = [sys.executable, "-m", "mavigc.mission.cli", "design", "--quick", "--seed", "1",
           "--quiet"]
    if regenerating():
        REF.mkdir(parents=True, exist_ok=True)
        p = subprocess.run([*cmd, "--out", str(igc), "--rollhold-out", str(rh)],
                           capture_output=True, text=True, cwd=ROOT)
        assert p.returncode == 0, p.stderr
        return
    _skip_unless_reference_numerics(json.loads(igc.read_text()))
    p = subprocess.run([*cmd, "--check", "--out", str(igc), "--rollhold-out", str(rh)],
                       capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stdout + p.stderr
    assert p.stdout.count("reproduced bit for bit") == 2, p.stdout
