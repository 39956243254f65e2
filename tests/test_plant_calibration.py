"""`python -m plant.calibrate` regenerates the packaged aircraft (plant issue: "a
reproducible calibration rewrites the data file from priors and targets").

On the machine that wrote data/mav150.toml the rewrite is byte-identical. The fit sits in a
flat valley, though: a round-off-level change (another BLAS kernel, an equation written in
another order) moves some parameters by tens of per cent at the same fit quality
(measured: swirl_gain 0.53 -> 0.32). So what must hold everywhere is that the regenerated
file reaches the same targets (the paper's trim and open-loop poles, the plant issue's
tolerances); if it is not byte-identical, the test says so, because the controller gains
are validated against the packaged file, not against a regenerated one.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

import mavigc.components.plant.params as pp
from mavigc.components.plant.calibrate import main
from mavigc.components.plant.linearize import open_loop_report
from mavigc.components.plant.paper import DESIGN_POINT, PAPER_OPEN_LOOP, PAPER_TRIM
from mavigc.components.plant.params import load_params
from mavigc.components.plant.trim import trim


def _values(path: Path) -> list[str]:
    return [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]


@pytest.mark.slow
def test_calibration_regenerates_the_packaged_aircraft(tmp_path):
    out = tmp_path / "mav150.toml"
    assert main(["--out", str(out), "--quiet"]) == 0
    packaged = Path(pp.__file__).with_name("data") / "mav150.toml"
    p = load_params(out)
    t = trim(p, 8.0)  # the paper's table of initial conditions, the tolerances
    for k, tol in (("alpha", 0.005), ("theta", 0.005), ("beta", 0.005), ("phi", 0.005),
                   ("elevator", 0.01), ("rudder", 0.01), ("thrust", 0.005)):
        assert abs(getattr(t, k) - PAPER_TRIM[k]) <= tol, k
    rep = open_loop_report(p, trim(p, *DESIGN_POINT))  # the paper's open-loop table
    for mode, key in (("short_period", "wn"), ("phugoid", "wn")):
        assert abs(rep[mode][key] / PAPER_OPEN_LOOP[mode][key] - 1) <= 0.10, mode
    assert abs(rep["spiral"]["pole"] / PAPER_OPEN_LOOP["spiral"]["pole"] - 1) <= 0.25
    assert rep["decoupled_spiral"]["pole"] < 0.0
    if _values(out) != _values(packaged):
        warnings.warn("plant.calibrate did not rewrite data/mav150.toml byte for byte on this "
                      "machine (round-off moved the fit in its flat valley); the packaged "
                      "gains are validated against the packaged file", stacklevel=1)
