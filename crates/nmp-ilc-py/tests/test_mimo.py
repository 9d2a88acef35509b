"""The step API of square multi-input plants: Controller.step returns one float per input (a list for m > 1,
a float for a single-input preset)."""

import math

import numpy as np
import pytest

import nmp_ilc


@pytest.mark.parametrize(
    "preset, state_dim, equilibrium_input",
    [("pvtol", 6, [1.0, 0.0]), ("quadruple-tank", 4, [3.15, 3.15])],
)
def test_a_two_input_preset_steps_to_a_list_of_two_floats(preset, state_dim, equilibrium_input):
    cfg = nmp_ilc.Config.preset(preset)
    ctrl = nmp_ilc.Controller(cfg)
    assert ctrl.state_dim == state_dim
    z0 = [0.0] * state_dim
    if preset == "quadruple-tank":
        z0 = [12.441864220183483, 13.166812925360238, 4.730260670665678, 4.986334403669725]
    u = ctrl.step(z0)
    assert isinstance(u, list) and len(u) == 2, u
    assert all(isinstance(x, float) and math.isfinite(x) for x in u), u
    # At the equilibrium, at sample 0, with the feedforward starting from zero: u = u_eq + K (z - z_eq) + v = u_eq.
    assert all(abs(x - e) < 1e-9 for x, e in zip(u, equilibrium_input)), u
    u2 = ctrl.step(np.array(z0))
    assert isinstance(u2, list) and len(u2) == 2
    assert ctrl.samples_done == 2
    with pytest.raises(ValueError, match="state_dim"):
        ctrl.step([0.0] * (state_dim + 1))
    assert ctrl.samples_done == 2


@pytest.mark.parametrize("preset", ["paper", "cart-pole-equations", "furuta"])
def test_a_single_input_preset_steps_to_a_float(preset):
    ctrl = nmp_ilc.Controller(nmp_ilc.Config.preset(preset))
    u = ctrl.step([0.0] * ctrl.state_dim)
    assert isinstance(u, float) and math.isfinite(u)


def test_run_of_a_two_input_preset_names_every_output_and_input():
    cfg = nmp_ilc.Config.preset("pvtol")
    cfg.iterations = 3
    r = nmp_ilc.run(cfg)
    it = r.iterations
    assert set(["error_rms", "error_rms_x", "error_rms_y"]) <= set(it)
    # error_rms is the vector norm: its square is the sum of the per-output squares.
    assert np.allclose(it["error_rms"] ** 2, it["error_rms_x"] ** 2 + it["error_rms_y"] ** 2, rtol=1e-9)
    assert it["error_rms"][2] < it["error_rms"][0]
    tr = r.traces(-1)
    for name in ["x_e_x", "x_e_y", "e_y_x", "e_y_y", "u_thrust", "u_moment", "v_thrust", "v_moment", "psi_x",
                 "psi_y", "eps_1"]:
        assert name in tr, (name, sorted(tr))
        assert len(tr[name]) == len(tr["t_s"])
    # The feedforward: m values per sample, sample-major.
    assert len(r.final_feedforward) == 2 * len(tr["t_s"])
    assert r.summary["design"]["decoupling_matrix"] == [[0.0, 0.1], [1.0, 0.0]]
