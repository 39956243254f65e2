"""The README walked through as a new user would, on a clean copy of the project (issue 15).

A copy of the working tree as a clone has it (`git ls-files`: tracked and new files, no
.venv, results or built FMUs) gets this test's virtual environment as `.venv` (a symlink,
so `.venv/bin/mav-igc` in the README's commands is the one installed here), then the
README's commands run in it, literally where they can be, and each must exit 0 and leave
its files where the README says (results/..., /tmp/..., never the project's root).

Every command in a README code block is in WALKED below with how it is walked; a new
command in the README fails `test_every_readme_command_is_walked` until it is added.
Not run here, and why (the README quotes their measured durations instead):
`make test` / `make test-fast` / `make bench` (this test is part of the first; the others
take minutes), the fresh-venv `pip install fmpy numpy` and the C host's LD_PRELOAD lines
(covered by tests/test_conformance.py (fresh venv) and tests/test_interop_c_host.py, see
docs/interop.md). Make targets run with `-o .venv/.installed`, so make does not rebuild
the symlinked environment.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"

#: README command (without its comment) -> how this file walks it
WALKED = {
    "make demo": "run (make -o .venv/.installed demo)",
    "make test": "not run: this test is part of it",
    ".venv/bin/mav-igc run scenarios/straight.toml": "run",
    ".venv/bin/mav-igc run scenarios/suite/crosswind_3ms.toml --scheme jacobi": "run",
    ".venv/bin/mav-igc robustness --perturbations nominal":
        "run on two missions (the README's flies all 16)",
    ".venv/bin/mav-igc campaign campaigns/wind.toml": "run with --runs 4 (200 runs: minutes)",
    ".venv/bin/mav-igc compare": "run on one mission, Gauss-Seidel only (the README's: the "
                                 "whole suite)",
    ".venv/bin/mav-igc trim --json": "run",
    ".venv/bin/mav-igc modes": "run",
    ".venv/bin/mav-igc design --quick": "run (test_design_quick_lands_in_results_design, slow)",
    ".venv/bin/mav-igc build --native --fmi 3": "run",
    ".venv/bin/pythonfmu build -f docs/examples/my_controller/my_controller.py -d fmus": "run",
    ".venv/bin/mav-igc run docs/examples/my_controller/rectangle.toml": "run",
    ".venv/bin/mav-igc compare scenarios/rectangle.toml --controller igc --controller "
    "fmus/MyController.fmu": "run with --schemes gauss-seidel --no-plots",
}


def readme_commands(text: str) -> list[str]:
    """Shell lines of the README's ``` / ```sh blocks, comments stripped (not the
    architecture drawing: a block whose lines are no commands)."""
    out = []
    for block in re.findall(r"```(?:sh)?\n(.*?)```", text, flags=re.S):
        for line in block.splitlines():
            cmd = re.sub(r"\s+#.*$", "", line).strip()
            if re.match(r"(make |\.venv/|python3? |/tmp/|LD_PRELOAD|PYTHONHOME|PYTHONPATH)",
                        cmd):
                out.append(cmd)
    return out


def test_every_readme_command_is_walked():
    cmds = readme_commands(README.read_text())
    assert len(cmds) >= 12, cmds
    missing = [c for c in cmds if c not in WALKED]
    assert not missing, f"README commands this walkthrough does not know: {missing}"
    stale = [c for c in WALKED if c not in cmds]
    assert not stale, f"walked commands no longer in the README: {stale}"


def test_readme_commands_use_python3_and_write_under_results_or_tmp():
    """`python` is missing on many systems; output options never point at the root."""
    for c in readme_commands(README.read_text()):
        assert not re.match(r"python\s", c), c
        for opt in re.findall(r"--(?:out|output-file)\s+(\S+)", c):
            assert opt.startswith(("results/", "/tmp/")), c


def test_readme_points_to_measured_durations():
    """The README states no figure of its own: durations live in docs/benchmarks.md,
    each with its date and load."""
    text = README.read_text()
    assert "docs/benchmarks.md" in text[text.index("## Quick start"):]
    bench = (ROOT / "docs" / "benchmarks.md").read_text()
    for target in ("make demo", "make test", "make test-fast", "make bench"):
        assert f"`{target}`" in bench, target
    assert "@@" not in text and len(text.splitlines()) <= 120


@pytest.fixture(scope="module")
def clone(tmp_path_factory) -> Path:
    """A clean copy of the project (what `git clone` of this working tree would give),
    with this test's environment as .venv."""
    dest = tmp_path_factory.mktemp("walkthrough") / "mav-igc"
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT,
                           capture_output=True, check=True).stdout.decode().split("\0")
    for rel in filter(None, files):
        src = ROOT / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)
    os.symlink(Path(sys.executable).parent.parent, dest / ".venv")
    assert not (dest / "results").exists() and not list((dest / "fmus").glob("*.fmu"))
    return dest


def sh(clone: Path, cmd: str, timeout: float = 900) -> subprocess.CompletedProcess:
    p = subprocess.run(cmd, shell=True, cwd=clone, capture_output=True, text=True,
                       timeout=timeout, env={**os.environ, "TERM": "dumb"})
    assert p.returncode == 0, f"{cmd}: exit {p.returncode}\n{p.stdout[-2000:]}\n{p.stderr[-2000:]}"
    return p


def root_files(clone: Path) -> set[str]:
    return {p.name for p in clone.iterdir()}


def test_walkthrough(clone, tmp_path):
    before = root_files(clone)
    # Quick start
    p = sh(clone, "make -o .venv/.installed demo")
    assert "rectangle: COMPLETE" in p.stdout
    for f in ("MavPlant.fmu", "IgcController.fmu", "WaypointSupervisor.fmu"):
        assert (clone / "fmus" / f).is_file()
    rect = clone / "results" / "rectangle"
    for f in ("summary.md", "summary.json", "timeseries.csv", "xy.png", "miss_rho.png",
              "states.png", "inputs.png", "altitude.png"):
        assert (rect / f).is_file(), f
    assert json.loads((rect / "summary.json").read_text())["status"] == "complete"
    # The commands
    p = sh(clone, ".venv/bin/mav-igc run scenarios/straight.toml")
    assert p.stdout.startswith("straight: COMPLETE") and "\r" not in p.stderr
    assert (clone / "results" / "straight" / "summary.md").is_file()
    p = sh(clone, ".venv/bin/mav-igc run scenarios/suite/crosswind_3ms.toml --scheme jacobi")
    assert p.stdout.startswith("crosswind_3ms: COMPLETE")
    p = sh(clone, ".venv/bin/mav-igc robustness --perturbations nominal "
                  "scenarios/straight.toml scenarios/suite/zigzag_40m.toml")
    assert "complete: 4 of 4" in p.stdout
    sh(clone, ".venv/bin/mav-igc campaign campaigns/wind.toml --runs 4")
    wind = clone / "results" / "campaigns" / "wind"
    for f in ("table.csv", "summary.json", "summary.md", "trajectories.png", "success.png",
              "cross_track_cdf.png"):
        assert (wind / f).is_file(), f
    p = sh(clone, ".venv/bin/mav-igc compare scenarios/straight.toml --schemes gauss-seidel")
    assert "suite: complete igc 1/1, baseline-pn 1/1, baseline-l1 1/1" in p.stdout
    for f in ("summary.md", "summary.json", "table.csv", "suite_tracks.png"):
        assert (clone / "results" / "compare" / f).is_file(), f
    d = json.loads(sh(clone, ".venv/bin/mav-igc trim --json").stdout)
    assert d["paper"]["alpha"] == 0.2286
    assert "paper's design point" in sh(clone, ".venv/bin/mav-igc modes").stdout
    sh(clone, ".venv/bin/mav-igc build --native --fmi 3")
    assert (clone / "fmus" / "native3" / "MavPlant.fmu").is_file()
    # Fly your own controller
    sh(clone, ".venv/bin/pythonfmu build -f docs/examples/my_controller/my_controller.py "
              "-d fmus")
    p = sh(clone, ".venv/bin/mav-igc run docs/examples/my_controller/rectangle.toml")
    assert p.stdout.startswith("my_controller_rectangle: COMPLETE")
    p = sh(clone, ".venv/bin/mav-igc compare scenarios/rectangle.toml --controller igc "
                  f"--controller fmus/MyController.fmu --schemes gauss-seidel --no-plots "
                  f"--out {tmp_path / 'mine'}")
    assert "suite: complete igc 1/1, MyController 1/1" in p.stdout
    # nothing landed in the project's root but results/ and fmus/ (README: built FMUs)
    assert root_files(clone) - before == {"results", "fmus"}


@pytest.mark.slow
def test_design_quick_lands_in_results_design(clone):
    p = sh(clone, ".venv/bin/mav-igc design --quick", timeout=1800)
    files = sorted(q.name for q in (clone / "results" / "design").iterdir())
    assert "igc_gain.json" in files, (files, p.stdout)
