"""The method switch of the full controller's tau_n (controller.internal_motion_params.method,
controllers/internal_motion.py): 7 and 8 hold method 9's G3 at 0 and 1, 9 schedules it
(G3 = G1 G2, eq. 4.74), and methods 1-6 are refused at validation."""
import numpy as np
import pytest
from pydantic import ValidationError

from haptic_sim.cli import main
from haptic_sim.config.controller import InternalMotionSpec
from haptic_sim.config.scenario import load_scenario
from haptic_sim.cosim import simulate
from haptic_sim.paths import SCENARIOS_DIR
from haptic_sim.signals import G1, G2, G3


def _log(method, *more):
    """method9_ict (the end-effector held, the ICT low at the start: G2 < 1) for 0.2 s, with G1
    from the spectrum, so that method 9's G3 is neither 0 nor 1."""
    scn = load_scenario(SCENARIOS_DIR / "method9_ict.yaml",
                        ["duration=0.2", "controller.internal_motion_params.G1=0.5",
                         f"controller.internal_motion_params.method={method}", *more])
    res = simulate(scn)
    assert res.status == "ok", res.reason
    return res.log


@pytest.fixture(scope="module")
def logs():
    return {m: _log(m) for m in (7, 8, 9)}


@pytest.mark.parametrize("method, held", [(7, 0.0), (8, 1.0)])
def test_methods_7_and_8_hold_G3(logs, method, held):
    g3 = logs[method].column(G3.column())
    assert np.all(g3 == held)
    assert np.all(logs[method].column(G1.column()) == 0.5)  # G1 and G2 still computed and logged


def test_method_9_schedules_G3_and_the_branches_differ(logs):
    log = logs[9]
    g3 = log.column(G3.column())
    assert np.array_equal(g3, log.column(G1.column()) * log.column(G2.column()))
    assert 0.0 < g3.min() and g3.max() < 1.0
    th = {m: logs[m].column("theta_m_rad")[-1] for m in (7, 8, 9)}
    assert th[7] < th[9] < th[8]  # the ICT branch lowers the base (towards 25 deg), the torque branch less


@pytest.mark.parametrize("bad", [1, 4, 6, 10])
def test_other_methods_are_refused_naming_the_field(bad):
    with pytest.raises(ValidationError, match=r"method .*7, 8 or 9"):
        InternalMotionSpec(method=bad)


def test_the_cli_refuses_method_4_with_exit_2(tmp_path, capsys):
    rc = main(["run", str(SCENARIOS_DIR / "method9_ict.yaml"), "--set", "controller.internal_motion_params.method=4",
               "--out", str(tmp_path / "r"), "--no-rrd", "--no-report"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "internal_motion_params" in err and "7, 8 or 9" in err


@pytest.mark.slow
def test_the_in_loop_comparison_gives_a_row_per_scenario_and_method():
    """batch/redundancy/in_loop.compare: the thesis scenario with the full controller and tau_n
    of each method, its force error, CRMS per motor and mean ICT."""
    from haptic_sim.batch.redundancy.in_loop import compare

    rows = compare(methods=(7, 8), names=["transparency"], workers=1)
    assert [(r["scenario"], r["method"], r["status"]) for r in rows] == [("transparency", 7, "ok"),
                                                                       ("transparency", 8, "ok")]
    for r in rows:
        assert r["force_error_max_N"]["norm"] >= 0 and len(r["motor_torque_rms_Nm"]) == 4 and 0 < r["ict_mean"] <= 1
