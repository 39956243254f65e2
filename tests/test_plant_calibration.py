"""`python -m plant.calibrate` reproduces the packaged data file (plant issue: "a
reproducible calibration rewrites the data file from priors and targets").

The fit sits in a flat valley: a round-off-level change of the equations of motion moves
some parameters by tens of per cent at the same fit quality (measured: swirl_gain 0.53 ->
0.32). So this test fails on any such change, and the fix is to re-run the calibration and
re-validate the controller gains and missions on the new file (they are a validated pair).
"""

from __future__ import annotations

from pathlib import Path

import plant.params as pp
from plant.calibrate import main


def _values(path: Path) -> list[str]:
    return [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]


def test_calibration_rewrites_the_packaged_data_file(tmp_path):
    out = tmp_path / "mav150.toml"
    assert main(["--out", str(out), "--quiet"]) == 0
    packaged = Path(pp.__file__).with_name("data") / "mav150.toml"
    assert _values(out) == _values(packaged)
