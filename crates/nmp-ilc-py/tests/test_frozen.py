"""Every result kept (issue 16): Python's run() and step API against the outputs frozen by
`scripts/freeze-outputs` in crates/nmp-ilc-cli/tests/data/frozen/ (the CLI's, which Python's run must equal),
to 1e-9 relative in every column. Columns renamed since the freeze (issue 17) are looked up through the tool's
one rename table (nmp_ilc.current_name)."""

import csv
import pathlib

import numpy as np
import pytest

import nmp_ilc

from test_nmp_ilc import drive, paper_plant

FROZEN = pathlib.Path(__file__).resolve().parents[2] / "nmp-ilc-cli" / "tests" / "data" / "frozen" / "run"


UNQUANTIZED = ["paper", "paper-fig9", "paper-fig9-viscous", "cart-pole-equations", "furuta", "double-cart-pole",
               "pvtol", "quadruple-tank"]


def frozen_columns(name, rows=None):
    with open(FROZEN / f"{name}-iterations.csv", newline="") as f:
        table = list(csv.DictReader(f))
    table = table if rows is None else table[:rows]
    return {c: np.array([float(r[c]) for r in table]) for c in table[0]}


def column(result, name):
    return result[name] if name in result else result[nmp_ilc.current_name(name)]


@pytest.mark.parametrize("preset", UNQUANTIZED)
def test_run_reproduces_the_frozen_iterations(preset):
    res = nmp_ilc.run(nmp_ilc.Config.preset(preset))
    got = res.iterations
    for name, want in frozen_columns(preset).items():
        np.testing.assert_allclose(column(got, name), want, rtol=1e-9, atol=0, err_msg=f"{preset} {name}")


def test_the_rename_table_maps_the_old_names():
    assert nmp_ilc.RENAMED_COLUMNS["xe_rms_m"] == "error_rms"
    assert nmp_ilc.current_name("final_xe_rms_m") == "final_error_rms"
    assert nmp_ilc.current_name("xe_rms_h1") == "error_rms_h1"
    assert nmp_ilc.current_name("psi_rms") == "psi_rms"
    assert not set(nmp_ilc.RENAMED_COLUMNS) & set(nmp_ilc.RENAMED_COLUMNS.values())


def test_step_api_reproduces_the_frozen_paper_run():
    cfg = nmp_ilc.Config.preset("paper")
    cfg.iterations = 5
    ctrl = nmp_ilc.Controller(cfg)
    drive(ctrl, paper_plant(ctrl))
    history = ctrl.history()
    for name, want in frozen_columns("paper", rows=5).items():
        got = np.array([float(column(row, name)) for row in history])
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=0, err_msg=f"step API {name}")
