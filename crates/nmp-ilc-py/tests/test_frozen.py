"""Every result kept (issue 16): Python's run() and step API against the outputs frozen by
`scripts/freeze-outputs` in crates/nmp-ilc-cli/tests/data/frozen/ (the CLI's, which Python's run must equal),
to 1e-9 relative in every column. Columns renamed since the freeze are looked up through RENAMED."""

import csv
import pathlib

import numpy as np
import pytest

import nmp_ilc

from test_nmp_ilc import drive, paper_plant

FROZEN = pathlib.Path(__file__).resolve().parents[2] / "nmp-ilc-cli" / "tests" / "data" / "frozen" / "run"

RENAMED = {
    "xe_rms_m": "error_rms",
    "ye_rms": "redefined_error_rms",
    "xe_max_m": "error_max",
    "theta_max_rad": "excursion_max",
    "u_max_n": "input_max",
    "v_rms_n": "feedforward_rms",
}

UNQUANTIZED = ["paper", "paper-fig9", "paper-fig9-viscous", "cart-pole-equations", "furuta", "double-cart-pole",
               "pvtol", "quadruple-tank"]


def frozen_columns(name, rows=None):
    with open(FROZEN / f"{name}-iterations.csv", newline="") as f:
        table = list(csv.DictReader(f))
    table = table if rows is None else table[:rows]
    return {c: np.array([float(r[c]) for r in table]) for c in table[0]}


def column(result, name):
    return result[name] if name in result else result[RENAMED.get(name, name)]


@pytest.mark.parametrize("preset", UNQUANTIZED)
def test_run_reproduces_the_frozen_iterations(preset):
    res = nmp_ilc.run(nmp_ilc.Config.preset(preset))
    got = res.iterations
    for name, want in frozen_columns(preset).items():
        np.testing.assert_allclose(column(got, name), want, rtol=1e-9, atol=0, err_msg=f"{preset} {name}")


def test_step_api_reproduces_the_frozen_paper_run():
    cfg = nmp_ilc.Config.preset("paper")
    cfg.iterations = 5
    ctrl = nmp_ilc.Controller(cfg)
    drive(ctrl, paper_plant(ctrl))
    history = ctrl.history()
    for name, want in frozen_columns("paper", rows=5).items():
        got = np.array([float(column(row, name)) for row in history])
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=0, err_msg=f"step API {name}")
