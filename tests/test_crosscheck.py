"""`stickslip crosscheck`: the OpenSees model of a case, and how close it comes to the engine.

The model-building logic (damping, settings, friction mapping, the refusal when OpenSees is
missing) is tested without openseespy; the OpenSees runs skip when it is not installed
(`pip install '.[opensees]'`).
"""
import math
import sys

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq

from analysis import crosscheck as xc
from analysis.buildings import G, load_building, rigid_block
from analysis.cli import main
from analysis.errors import InputError
from analysis.runs import SimulationParams


def cli(argv):
    try:
        return main([str(a) for a in argv])
    except SystemExit as exc:
        return exc.code


# --- without OpenSees ------------------------------------------------------------------------

@pytest.mark.parametrize("spec", ["paper-sdof:T=0.5", "paper-4story"])
def test_dashpot_network_damps_as_the_engine_does(spec):
    """The network's damping matrix D (ground-relative base and floors) must damp the floors
    by the engine's C_f when the base is held, and not damp a rigid sliding motion at all."""
    b = load_building(spec)
    D = np.zeros((b.n + 1, b.n + 1))
    for i, j, c in xc.dashpots(b):
        e = np.zeros(b.n + 1)
        e[i], e[j] = 1.0, -1.0
        D += c * np.outer(e, e)
    scale = np.abs(b.C_f).max()
    assert np.abs(D[1:, 1:] - b.C_f).max() < 1e-12 * scale  # round-off of T^T C_f T
    assert np.abs(D @ np.ones(b.n + 1)).max() < 1e-12 * scale


def test_settings_by_name_or_stick_displacement_and_steps():
    usual, fine, custom = xc.parse_settings("usual, fine,1e-6:20")
    assert (usual, fine) == (xc.SETTINGS["usual"], xc.SETTINGS["fine"])
    assert (custom.stick_disp, custom.steps) == (1e-6, 20)
    # kInit from the stick displacement: mu W / u_y
    assert custom.kinit(0.05, 1000.0) == pytest.approx(0.05 * 1000.0 / 1e-6, rel=1e-15)


@pytest.mark.parametrize("text", ["coarse", "0:4", "1e-6:0", "1e-6", "nan:4", "1e-6:2.5", ","])
def test_bad_settings_refused_naming_them(text):
    with pytest.raises(InputError, match="^--settings: "):
        xc.parse_settings(text)


def test_friction_models_map_to_opensees():
    p = SimulationParams(record="r", model="FM3", mu_d=0.05, mu_s=0.1, v_s=0.04).validated()
    assert xc.friction_model(p) == ("VelDependent", 0.1, 0.05, 25.0)  # muSlow, muFast, 1/v_s
    assert xc.friction_model(SimulationParams(record="r").validated()) == ("Coulomb", 0.05)


@pytest.mark.parametrize("flags, named", [
    (["--model", "FM2", "--mu-s", 0.1], "--model: model = 'FM2' has no OpenSees counterpart"),
    (["--model", "FM3", "--mu-s", 0.1, "--delta", 2], "--delta: delta = 2.0"),
])
def test_cases_opensees_cannot_model_refused_in_one_line(flags, named, capsys, monkeypatch):
    monkeypatch.setattr(xc, "simulate", _no_simulation)
    assert cli(["crosscheck", "--record", "elcentro_1940_s00e", *flags]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and named in err, err


def test_missing_openseespy_refused_in_one_line_before_any_simulation(capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "openseespy", None)  # import openseespy... fails
    monkeypatch.setitem(sys.modules, "openseespy.opensees", None)
    monkeypatch.setattr(xc, "simulate", _no_simulation)
    assert cli(["crosscheck", "--record", "elcentro_1940_s00e"]) == 2
    err = capsys.readouterr().err
    assert err == ("stickslip: error: crosscheck: OpenSees is not installed; "
                   "pip install '.[opensees]'\n")


def _no_simulation(*args, **kwargs):
    raise AssertionError("a refused cross-check must not simulate")


# --- with OpenSees ---------------------------------------------------------------------------

def _constant_push(a0: float, seconds: float, dt: float = 0.01) -> np.ndarray:
    """A ground acceleration of -a0 from t = 0: the block is pushed towards +u."""
    return np.full(int(round(seconds / dt)) + 1, -a0)


def test_friction_pendulum_peak_against_its_energy_balance():
    """A rigid block on singleFPBearing (R = 2 m, Coulomb mu 0.05) pushed by a constant 0.2 g
    from rest slides out and stops at u_p, where the work of the push equals the bearing's
    work. OpenSees' bearing carries N = W / (1 - mu x - x^2), x = u / R, while sliding (its
    normal force takes the shear force's share, qb u / R); the linear W / R u of the engine is
    its small-x limit. Measured agreement 2e-8 at the fine settings (stick displacement 1e-7 m
    on 0.56 m), so 1e-6."""
    pytest.importorskip("openseespy.opensees")
    R, mu, a0 = 2.0, 0.05, 0.2 * G
    block = rigid_block(1000.0).on("pendulum", R, "test")
    run = xc.run_opensees(block, _constant_push(a0, 2.0), 0.01, ("Coulomb", mu),
                          xc.SETTINGS["fine"])

    def work_left(u):  # per unit mass: the bearing's work G R int (mu + x) / (1 - mu x - x^2)
        return G * R * quad(lambda x: (mu + x) / (1 - mu * x - x * x), 0, u / R)[0] - a0 * u

    u_p = brentq(work_left, 1e-3, 1.5)  # 0.5634 m; the linear law's would be 2 R (a0/g - mu) = 0.6
    assert run.peaks["base_disp_max"] == pytest.approx(u_p, rel=1e-6)


def test_velocity_strengthening_slide_against_an_independent_integration():
    """A rigid block on flatSliderBearing with VelDependent friction rising from mu_s = 0.03
    at rest to mu_d = 0.08 (v_s = 0.05 m/s), pushed by 0.06 g: it breaks away and speeds up
    towards the speed where mu(v) g = 0.06 g. Its displacement after 2 s against DOP853 on
    u'' = a0 - g mu(u'), rtol 1e-12. Measured 1.9e-4 at the fine settings (OpenSees' stick
    regularisation: 2.6e-5 at a stick displacement of 1e-8 m, 7e-4 at 1e-6), so 1e-3."""
    pytest.importorskip("openseespy.opensees")
    mu_s, mu_d, v_s, a0 = 0.03, 0.08, 0.05, 0.06 * G
    p = SimulationParams(record="r", model="FM3", mu_d=mu_d, mu_s=mu_s, v_s=v_s)
    friction = ("VelDependent", mu_s, mu_d, 1 / v_s)  # as friction_model maps FM3
    assert xc.friction_model(p) == friction
    run = xc.run_opensees(rigid_block(1000.0), _constant_push(a0, 2.0), 0.01, friction,
                          xc.SETTINGS["fine"])

    def slide(t, y):
        return [y[1], a0 - G * (mu_d - (mu_d - mu_s) * math.exp(-abs(y[1]) / v_s))]

    u = solve_ivp(slide, (0.0, 2.0), [0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-14).y[0, -1]
    assert run.peaks["base_disp_residual"] == pytest.approx(u, rel=1e-3)


def test_fine_opensees_agrees_with_the_engine_fm1_sdof(elcentro, capsys):
    """The paper's SDOF (T = 0.5 s) under the first 10 s of El Centro, FM1 mu_d 0.05, as the
    command prints it. Measured at the fine settings: base displacement 0.62 % above the
    engine's (OpenSees' stick regularisation: its creep in every stick phase adds up), the
    floor peaks 4e-5; so 2 % and 3e-4."""
    pytest.importorskip("openseespy.opensees")
    assert cli(["crosscheck", "--building", "paper-sdof:T=0.5", "--record", elcentro,
                "--duration", 10, "--model", "FM1", "--settings", "fine"]) == 0
    out = capsys.readouterr().out
    for label, tolerance in (("peak base displacement", 2e-2),
                             ("peak top floor displacement", 3e-4),
                             ("peak top floor absolute acceleration", 3e-4),
                             ("peak storey drift", 3e-4)):
        line = next(line for line in out.splitlines() if label in line)
        percent = float(line.split("(")[-1].removesuffix(" %)"))  # OpenSees' vs the engine's
        assert abs(percent) / 100 <= tolerance, line


def test_fine_opensees_agrees_with_the_engine_stribeck_4story(elcentro):
    """The paper's 4-storey building, first 10 s of El Centro, FM3 mu_d 0.05, mu_s 0.10, v_s
    0.0423, delta 1 = VelDependent muSlow 0.10, muFast 0.05: measured at the fine settings
    3.4e-4 on the base displacement, at most 8.3e-5 on the floor peaks; so 1.5e-3 and 4e-4."""
    pytest.importorskip("openseespy.opensees")
    check = xc.crosscheck(SimulationParams(record=str(elcentro), duration=10.0, model="FM3",
                                           mu_d=0.05, mu_s=0.10), "fine")
    peaks = check.opensees[0].peaks
    assert peaks["base_disp_max"] == pytest.approx(check.row["base_disp_max"], rel=1.5e-3)
    for q in ("top_disp_max", "top_acc_max", "drift_max"):
        assert peaks[q] == pytest.approx(check.row[q], rel=4e-4), q


def test_fine_opensees_agrees_with_the_engine_rising_law_pendulum(elcentro):
    """The paper's SDOF (T = 0.5 s) on a friction pendulum of R = 2 m, first 10 s of El Centro,
    FM3 with friction rising from mu_s 0.03 at rest to mu_d 0.06 (singleFPBearing,
    VelDependent muSlow 0.03, muFast 0.06): measured at the fine settings 8.3e-5 on the base
    displacement, 7.5e-4 on the floor peaks; so 4e-4 and 3e-3."""
    pytest.importorskip("openseespy.opensees")
    check = xc.crosscheck(SimulationParams(record=str(elcentro), building="paper-sdof:T=0.5,R=2.0",
                                           duration=10.0, model="FM3", mu_d=0.06, mu_s=0.03),
                          "fine")
    peaks = check.opensees[0].peaks
    assert peaks["base_disp_max"] == pytest.approx(check.row["base_disp_max"], rel=4e-4)
    for q in ("top_disp_max", "top_acc_max", "drift_max"):
        assert peaks[q] == pytest.approx(check.row[q], rel=3e-3), q
