"""Tests of the Python bindings: configs, runs, the step API against a Python plant, the errors."""

import math

import numpy as np
import pytest

import nmp_ilc

FIVE = "[simulation]\niterations = 5\n"


class CartPole:
    """The true plant of the `paper` preset, eq. (2), integrated by RK4 with the input held over each control
    period (one step per period: `substeps = 1`). The preset has no disturbance and no friction
    (`disturbance_amplitude_n = 0`, `coulomb_friction_n = viscous_friction_n_s_per_m = 0`), so the force on the
    cart is u. The arithmetic is in the order of `CartPoleParameters::vector_field` and `rk4_step`."""

    def __init__(self, z0, h, m_c=1.378, m_p=0.051, g=9.81, l=0.352):
        self.z = list(z0)
        self.h = h
        self.m_c, self.m_p, self.g, self.l = m_c, m_p, g, l

    def f(self, z, force):
        m_c, m_p, g, l = self.m_c, self.m_p, self.g, self.l
        s, c = math.sin(z[2]), math.cos(z[2])
        w2 = z[3] * z[3]
        inv_m = 1.0 / (m_c + m_p * s * s)
        x_acc = (-m_p * g * s * c + m_p * l * w2 * s + force) * inv_m
        th_acc = ((m_c + m_p) * g / l * s - m_p * w2 * s * c - force * c / l) * inv_m
        return [z[1], x_acc, z[3], th_acc]

    def hold(self, u):
        z, h = self.z, self.h
        k1 = self.f(z, u)
        k2 = self.f([z[i] + k1[i] * (0.5 * h) for i in range(4)], u)
        k3 = self.f([z[i] + k2[i] * (0.5 * h) for i in range(4)], u)
        k4 = self.f([z[i] + k3[i] * h for i in range(4)], u)
        self.z = [z[i] + (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * (h / 6.0) for i in range(4)]


def drive(ctrl, plant, as_array=False):
    """The caller's loop: measure, step, hold, until learning stops."""
    while ctrl.is_learning:
        z = np.array(plant.z) if as_array else plant.z
        plant.hold(ctrl.step(z))


def paper_plant(ctrl):
    return CartPole([0.13, -0.13, -0.1, 0.2], ctrl.control_period_s)


def test_step_api_with_a_python_plant_reproduces_run():
    cfg = nmp_ilc.Config.preset("paper")
    cfg.iterations = 5
    res = nmp_ilc.run(cfg)
    ctrl = nmp_ilc.Controller(cfg)
    assert (ctrl.control_period_s, ctrl.samples_per_period, ctrl.state_dim) == (0.001, 2000, 4)
    drive(ctrl, paper_plant(ctrl))
    assert ctrl.iteration == 5
    assert ctrl.stop_reason == "budget"
    history = ctrl.history()
    assert [row["iteration"] for row in history] == [0, 1, 2, 3, 4]
    expected = res.iterations["error_rms"]
    assert len(expected) == 5
    got = np.array([row["error_rms"] for row in history])
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=0)
    # Learning happened: the error fell.
    assert got[-1] < 0.2 * got[0]


def test_iterations_summary_traces():
    res = nmp_ilc.run(nmp_ilc.Config.from_toml(FIVE))
    it = res.iterations
    assert list(it)[:3] == ["iteration", "error_rms", "redefined_error_rms"]
    assert it["iteration"].dtype == np.int64 and list(it["iteration"]) == [0, 1, 2, 3, 4]
    assert all(isinstance(v, np.ndarray) and v.shape == (5,) for v in it.values())
    s = res.summary
    assert s["iterations"] == 5 and s["preset"] == "paper" and s["law"] == "paper"
    assert s["diverged"] is False and s["final_error_rms"] == it["error_rms"][-1]
    assert "unstable_zeros" in s["design"]
    assert s["units"] == {"error": "m", "redefined_error": "m/s", "excursion": "rad", "input": "N"}
    tr = res.traces(4)
    assert list(tr) == ["t_s", "x_c", "x_c_dot", "theta", "theta_dot", "x_e", "e_y", "u", "v", "psi", "eps_1"]
    assert all(v.shape == (2000,) for v in tr.values())
    np.testing.assert_array_equal(res.traces(-1)["u"], tr["u"])
    assert res.stop_reason == "budget" and len(res) == 5 and res.final_feedforward.shape == (2000,)
    with pytest.raises(IndexError):
        res.traces(5)
    with pytest.raises(IndexError):
        res.traces(-6)


def test_config_round_trip_file_and_presets(tmp_path):
    cfg = nmp_ilc.Config.preset("paper")
    assert nmp_ilc.Config.from_toml(cfg.to_toml()) == cfg
    assert cfg.warnings == []
    path = tmp_path / "five.toml"
    path.write_text(FIVE)
    from_file = nmp_ilc.Config.from_file(path)
    assert from_file.name == "five" and from_file.iterations == 5
    assert "paper" in nmp_ilc.Config.presets() and "furuta" in nmp_ilc.Config.presets()
    furuta = nmp_ilc.Config.preset("furuta")
    assert furuta.state_names != cfg.state_names
    with pytest.raises(ValueError, match="iterations"):
        cfg.iterations = 0


def test_a_feedforward_file_beside_the_config_file_starts_the_run(tmp_path):
    first = nmp_ilc.run(nmp_ilc.Config.from_toml(FIVE))
    last = first.traces(-1)
    folder = tmp_path / "configs"
    folder.mkdir()
    rows = "".join(f"{float(t)!r},{float(v)!r}\n" for t, v in zip(last["t_s"], last["v"]))
    (folder / "v.csv").write_text("t_s,v\n" + rows)
    (folder / "more.toml").write_text('[controller]\ninitial_feedforward = { file = "v.csv" }\n')
    cfg = nmp_ilc.Config.from_file(folder / "more.toml")
    assert f'file = "{folder / "v.csv"}"' in cfg.to_toml()
    cfg.iterations = 1
    np.testing.assert_array_equal(nmp_ilc.run(cfg).traces(0)["v"], last["v"])
    # From text, a relative path is the working folder's: here there is no such file.
    with pytest.raises(ValueError, match="initial_feedforward: cannot read data file"):
        nmp_ilc.Config.from_toml('[controller]\ninitial_feedforward = { file = "no-such-v.csv" }\n')


def test_general_plant_traces_are_named_by_state():
    cfg = nmp_ilc.Config.preset("furuta")
    cfg.iterations = 2
    res = nmp_ilc.run(cfg)
    tr = res.traces(0)
    for name in cfg.state_names + ["x_e", "e_y", "u", "v", "psi", "eps_1"]:
        assert name in tr, (name, list(tr))


def test_bad_config_names_the_key():
    with pytest.raises(ValueError, match="no_such_key"):
        nmp_ilc.Config.from_toml("[plant]\nno_such_key = 1\n")
    with pytest.raises(ValueError, match="wait_periods"):
        nmp_ilc.Config.from_toml("[controller]\nwait_periods = -1\n")
    with pytest.raises(ValueError, match="no_such_preset"):
        nmp_ilc.Config.preset("no_such_preset")
    with pytest.raises(ValueError):
        nmp_ilc.Config.from_file("/no/such/file.toml")


def test_step_with_the_wrong_length_raises_value_error():
    ctrl = nmp_ilc.Controller(nmp_ilc.Config.preset("paper"))
    with pytest.raises(ValueError, match="state_dim"):
        ctrl.step([0.0, 0.0])
    with pytest.raises(ValueError):
        ctrl.step(np.zeros(5))
    assert ctrl.samples_done == 0
    assert isinstance(ctrl.step(np.array([0.13, -0.13, -0.1, 0.2])), float)
    assert isinstance(ctrl.step((0.13, -0.13, -0.1, 0.2)), float)
    assert ctrl.samples_done == 2 and ctrl.history() == []


def test_diverged_run_raises_with_the_partial_result():
    cfg = nmp_ilc.Config.from_toml("[controller]\nlearning_gain = -150.0\n[simulation]\niterations = 10\n")
    with pytest.raises(nmp_ilc.DivergedError, match="design region") as info:
        nmp_ilc.run(cfg)
    res = info.value.result
    assert isinstance(res, nmp_ilc.RunResult)
    assert res.stop_reason == "left-design-region"
    assert res.summary["diverged"] is True
    assert len(res.iterations["error_rms"]) == len(res) >= 1
    assert issubclass(nmp_ilc.DivergedError, RuntimeError)


def test_step_out_of_the_design_region_raises_diverged_error():
    ctrl = nmp_ilc.Controller(nmp_ilc.Config.preset("paper"))
    ctrl.step([0.13, -0.13, -0.1, 0.2])
    with pytest.raises(nmp_ilc.DivergedError, match="design region") as info:
        ctrl.step([0.0, 0.0, 2.0, 0.0])
    assert info.value.result is None
    assert not ctrl.is_learning and ctrl.stop_reason == "left-design-region"
    # Back in the region, the controller goes on (applying the last v, without learning).
    assert isinstance(ctrl.step([0.13, -0.13, -0.1, 0.2]), float)
    assert ctrl.samples_done == 2 and ctrl.iteration == 0


def test_realtime_mode_learns_and_refuses_no_wait_periods():
    cfg = nmp_ilc.Config.from_toml("[simulation]\niterations = 3\n")
    ctrl = nmp_ilc.Controller(cfg, realtime=True)
    assert ctrl.realtime
    drive(ctrl, paper_plant(ctrl), as_array=True)
    assert ctrl.iteration == 3 and ctrl.stop_reason == "budget"
    xe = [row["error_rms"] for row in ctrl.history()]
    assert xe[-1] < xe[0]
    no_wait = nmp_ilc.Config.from_toml("[controller]\nwait_periods = 0\n")
    nmp_ilc.Controller(no_wait)  # synchronous: fine
    with pytest.raises(ValueError, match="wait_periods|n_k"):
        nmp_ilc.Controller(no_wait, realtime=True)


def test_reprs():
    cfg = nmp_ilc.Config.preset("paper")
    assert repr(cfg).startswith("Config(name=\"paper\"")
    assert repr(nmp_ilc.Controller(cfg)).startswith("Controller(state_dim=4")


def test_run_with_an_external_plant_says_why_in_words():
    cfg = nmp_ilc.Config.from_toml('[plant]\nmodel = "external"\ncommand = ["python3", "plant.py"]\n')
    with pytest.raises(ValueError) as info:
        nmp_ilc.run(cfg)
    message = str(info.value)
    assert "external" in message and "python3 plant.py" in message, message
    assert "Controller(cfg).step" in message, message
    for dump in ["ExternalSpec", "Command(", "timeout_s", "source:"]:
        assert dump not in message, message
