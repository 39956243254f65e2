"""`mav-igc design --method paper` (issue 21): the paper's synthesis as written, LMI (lmi1,
bounded-real form) with a GA-chosen slack N_d, on the Theorem-I model with a free d column.

References: the slack lemma (de Oliveira, Bernussou, Geromel 1999): with N_d = P the
Lyapunov matrix of a Schur-stable closed loop (A' P A - P < 0), the LMI holds at that
loop's gain, so the LMI with that slack fixed is feasible; the paper's model, eqs. x31 and
x41 (x1' = x2, x2' = (N - 1) a_c, sign as printed); the stored packaged result of the
method (src/mavigc/components/igc/data/igc_gain_paper*.json) for what it gives.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "src" / "mavigc" / "components" / "igc" / "data"


def test_paper_model_is_theorem_one_as_printed():
    """x1' = x2 and x2' = +(N - 1) a_c: the x2 row is (N - 1) times the linearised a_c."""
    from mavigc.components.igc.igc_model import XI
    from mavigc.components.igc.paperdesign import PaperSpec, paper_models

    m = paper_models(None, PaperSpec(), (8.0, 0.8, 1.0))
    assert m.guidance == "theorem1" and m.guidance_sign == 1.0
    assert m.A[XI.X1, XI.X2] == 1.0 and np.count_nonzero(m.A[XI.X1]) == 1
    assert np.allclose(m.A[XI.X2, :9], 2.0 * m.ac_row[:9], rtol=1e-15, atol=0)
    assert m.A[XI.X2, XI.DR] == pytest.approx(2.0 * m.ac_row[9], rel=1e-15)
    assert m.C.shape == (7, 15)  # the paper's seven outputs


def test_lyapunov_slack_makes_the_lmi_feasible_and_the_gain_comes_from_it():
    """N_d = the Lyapunov matrix of the loop closed by a stabilising gain (the packaged
    seven-output one on its design model): the LMI with that slack is feasible and returns
    an F (the LMI's own) that stabilises the generalised plant."""
    pytest.importorskip("cvxpy")
    from mavigc.components.igc.designer import DesignSpec, igc_cases
    from mavigc.components.igc.igc_model import YI
    from mavigc.components.igc.paperdesign import SlackLmi, _lyapunov_slack
    from mavigc.components.igc.synthesis import balance, gain_map, generalised_plant
    from mavigc.components.igc.weights import Weights

    F0 = np.array(json.loads((DATA / "igc_gain_paper_outputs.json").read_text())["F"])
    cs = igc_cases(None, DesignSpec(outputs="paper"), quick=True)
    g = balance(generalised_plant(cs.models["design_point"], Weights(), tracked=(YI.H, YI.X1)))
    N = _lyapunov_slack(g, F0)
    A = g.A + g.Bu @ F0 @ g.Cy
    assert np.allclose(A.T @ N @ A - N, -np.eye(A.shape[0]), atol=1e-8 * np.abs(N).max())
    F, gam, status = SlackLmi(g, gain_map()).solve(N)
    assert F is not None and np.isfinite(gam), status
    assert np.max(np.abs(np.linalg.eigvals(g.A + g.Bu @ F @ g.Cy))) < 1.0
    assert not np.allclose(F, F0)  # the LMI's gain, not the slack's
    assert _lyapunov_slack(g, np.zeros_like(F0)) is None  # the open loop: no slack


@pytest.mark.parametrize("stem", ["paper", "paper_flyable"])
def test_packaged_paper_method_results_say_what_they_gave(stem):
    """The packaged results of the two methods: made by the named command, reported (not
    gated); the paper's own does not stabilise the loop that flies, the flyable one does."""
    igc = json.loads((DATA / f"igc_gain_{stem}.json").read_text())
    rh = json.loads((DATA / f"rollhold_gain_{stem}.json").read_text())
    method = stem.replace("_", "-")
    for d in (igc, rh):
        assert d["provenance"]["command"] == f"mav-igc design --method {method} --seed 1"
        assert d["method"] == "paper" and d["acceptance"]["gated"] is False
        assert d["outputs"] == ["q", "theta", "h", "p", "r", "phi", "x1"]
    flying = [v[0] for k, v in igc["flying_loop"].items() if k != "note"]
    if stem == "paper":
        assert igc["guidance"] == "theorem1" and igc["guidance_sign"] == 1.0
        assert "reference_range" not in igc  # the law feeds d unscaled
        assert min(flying) > 1.0  # unstable at every range, heading and course
        assert igc["acceptance"]["missions"]["failures"]  # it does not fly
    else:
        assert igc["guidance"] == "kinematic" and igc["reference_range"] == 40.0
        assert max(flying) < 1.0


@pytest.mark.slow
def test_design_method_paper_runs_and_reports(tmp_path):
    """`mav-igc design --method paper --quick`: writes the pair it found, prints gamma, the
    spectral radii, the margins, the linear checks and the screen, exits 1 (it does not
    pass them)."""
    out = tmp_path / "igc_gain.json"
    p = subprocess.run([sys.executable, "-m", "mavigc.mission.cli", "design", "--method", "paper",
                        "--quick", "--quiet", "--out", str(out)], capture_output=True,
                       text=True, cwd=ROOT)
    assert p.returncode == 1, p.stdout + p.stderr
    for text in ("gamma", "spectral radius, 0/1/2 extra samples", "loop that flies",
                 "margins at design_point", "linear checks:", "mission screen:",
                 "reported, not gated"):
        assert text in p.stdout, (text, p.stdout)
    d = json.loads(out.read_text())
    assert d["method"] == "paper" and d["guidance"] == "theorem1" and d["quick"] is True
    assert (tmp_path / "rollhold_gain.json").exists()
