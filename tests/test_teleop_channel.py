"""The teleoperation channel (haptic_sim/teleop/channel.py, eq. C.1) and stabilisers
(haptic_sim/teleop/stabiliser.py, eq. S.1-S.3), checked against hand computations."""
import numpy as np
import pytest

from haptic_sim.teleop.channel import DelayLine
from haptic_sim.teleop.stabiliser import PassivityPort

Tc = 1e-3


def test_constant_delay_is_exact_in_samples():
    line = DelayLine(0.050, Tc, initial=[-1.0])
    got = []
    for k in range(200):
        line.send(k, [k])
        got.append(line.receive(k)[0])
    got = np.array(got)
    assert np.all(got[:50] == -1.0)  # nothing has arrived before T
    assert np.array_equal(got[50:], np.arange(150))  # then x(k - 50) exactly


def test_jitter_is_seeded_bounded_and_never_goes_back_in_time():
    def run(seed):
        line = DelayLine(0.010, Tc, initial=[-1.0], jitter_s=0.005, seed=seed)
        out = []
        for k in range(2000):
            line.send(k, [k])
            out.append(line.receive(k)[0])
        return np.array(out), line

    a, line = run(3)
    b, _ = run(3)
    assert np.array_equal(a, b)  # determinism
    k = np.arange(2000)
    age = k - a
    valid = a >= 0
    # delay between T and T + jitter (C.1, U[0, 5 ms] rounded to samples): 10..15 samples
    assert age[valid].min() >= 10 and age[valid].max() <= 15
    assert np.all(np.diff(a[valid]) >= 0)  # hold-last: an overtaken packet is dropped
    assert line.dropped_late > 0  # and with 5 samples of jitter some are overtaken


def test_packet_loss_holds_the_last_packet_at_the_set_rate():
    line = DelayLine(0.0, Tc, initial=[-1.0], loss=0.2, seed=1)
    out = []
    for k in range(20000):
        line.send(k, [k])
        out.append(line.receive(k)[0])
    out = np.array(out)
    # the fraction of samples whose packet did not arrive is the loss probability
    # (binomial: std sqrt(0.2 * 0.8 / 20000) = 0.0028, 4 sigma tolerance)
    assert line.lost / line.sent == pytest.approx(0.2, abs=0.012)
    held = out != np.arange(20000)
    assert np.count_nonzero(held) == line.lost
    # a held value is the newest packet received before: the previous reading
    assert np.all(out[1:][held[1:]] == out[:-1][held[1:]])


def test_bad_channel_parameters_are_refused():
    with pytest.raises(ValueError):
        DelayLine(-1e-3, Tc, initial=[0.0])
    with pytest.raises(ValueError):
        DelayLine(0.0, Tc, initial=[0.0], loss=1.0)


# ---------------------------------------------------------------- passivity observer / controller
def test_energy_bookkeeping_by_hand():
    """S.2-S.3 with three samples worked by hand (Tc = 1 ms): powers p = e f of 2, -3, 5 W."""
    port = PassivityPort(Tc, "impedance")
    port.step([2.0], [1.0], E_in_remote=1.0, active=False)  # p = +2 W: E_out = 2 mJ
    port.step([3.0], [-1.0], E_in_remote=1.0, active=False)  # p = -3 W: E_in = 3 mJ
    port.step([5.0], [1.0], E_in_remote=1.0, active=False)  # p = +5 W: E_out = 7 mJ
    assert port.E_out == pytest.approx(7e-3, rel=1e-12)
    assert port.E_in == pytest.approx(3e-3, rel=1e-12)
    assert port.W == pytest.approx(1.0 - 7e-3, rel=1e-12)
    assert port.E_diss == 0.0


def test_impedance_controller_dissipates_exactly_the_excess():
    """The remote side has put in 4 mJ; the port wants to give 2 mJ per sample (e = 2 N at
    f = 1 m/s): two samples pass, the third is cut by the series damper alpha = X/(Tc f^2)."""
    port = PassivityPort(Tc, "impedance")
    outs = [port.step([2.0], [1.0], E_in_remote=4e-3)[0] for _ in range(3)]
    assert outs[:2] == [2.0, 2.0]
    assert outs[2] == pytest.approx(0.0, abs=1e-12)  # alpha = 2e-3 / (1e-3 * 1) = 2 N s/m
    assert port.gain == pytest.approx(2.0)
    assert port.E_out == pytest.approx(4e-3, rel=1e-12)
    assert port.E_diss == pytest.approx(2e-3, rel=1e-12)
    assert port.W == pytest.approx(0.0, abs=1e-15)


def test_admittance_controller_changes_the_flow_and_respects_its_cap():
    port = PassivityPort(Tc, "admittance", max_gain=0.1)
    f = port.step([10.0], [1.0], E_in_remote=0.0)  # X = 10 mJ: beta = X/(Tc e^2) = 0.1, f' = 0
    assert f[0] == pytest.approx(0.0, abs=1e-12) and port.E_diss == pytest.approx(1e-2)
    f = port.step([20.0], [1.0], E_in_remote=0.0)  # beta wanted 0.05: allowed, f' = 1 - 0.05*20 = 0
    assert f[0] == pytest.approx(0.0, abs=1e-12)
    f = port.step([5.0], [1.0], E_in_remote=0.0)  # beta wanted 0.2 > cap 0.1: f' = 0.5
    assert f[0] == pytest.approx(0.5) and port.W == pytest.approx(-2.5e-3)  # the capped PC leaves W < 0


def test_a_delayed_spring_coupling_is_made_passive():
    """A 1-D position-position spring K = 2000 N/m over a 40 ms channel: the operator moves
    the master sinusoidally (2 Hz, 10 mm), the slave is a 1 kg mass on the coupling.
    Unstabilised, a port gives out more than the other side has put in (S.3 < 0 by mJ: the
    delay generates energy); with the controller at both ports S.3 stays >= 0 at every sample
    (to round-off) and the energy kept out is logged."""
    n, d, K, m = 4000, 40, 2000.0, 1.0
    t = np.arange(n) * Tc
    xm = 0.01 * np.sin(2 * np.pi * 2 * t)
    vm = 0.01 * 2 * np.pi * 2 * np.cos(2 * np.pi * 2 * t)

    def run(active):
        pm, ps = PassivityPort(Tc, "impedance"), PassivityPort(Tc, "impedance")
        to_master, to_slave, xs_hist = [0.0] * n, [0.0] * n, [0.0] * n
        xs = vs = 0.0
        W_min = 0.0
        for k in range(n):
            km = max(k - d, 0)
            em = K * (xs_hist[km] - xm[k])  # force on the master from the delayed slave position
            es = K * (xm[km] - xs)
            em = pm.step([em], [vm[k]], to_master[k - d] if k >= d else 0.0, active)[0]
            es = ps.step([es], [vs], to_slave[k - d] if k >= d else 0.0, active)[0]
            to_master[k], to_slave[k] = ps.E_in, pm.E_in  # what each side sends: its own E_in
            W_min = min(W_min, pm.W, ps.W)
            xs_hist[k] = xs
            vs += es / m * Tc  # symplectic Euler of the slave mass
            xs += vs * Tc
        return W_min, pm.E_diss + ps.E_diss

    W_off, diss_off = run(False)
    W_on, diss_on = run(True)
    assert W_off < -1e-3 and diss_off == 0.0
    assert W_on >= -1e-12
    assert diss_on > 1e-3


def test_drift_correction_returns_the_drift_only_as_the_energy_allows():
    """L.2 (haptic_sim/teleop/coupling.py) at the position-force slave's admittance port, c =
    20 /s. Free space (F_e = 0: the port's power is zero, its controller idle): the drift
    decays geometrically, d_k = d_0 (1 - c Tc)^k, to round-off. In contact with no energy
    received from the master (E_in = 0), the correction that would press the probe further
    into the block (output power) is blocked by the controller: the drift does not move and
    S.3 stays >= 0; with energy received it moves back."""
    from haptic_sim.config.teleop import TeleopSpec
    from haptic_sim.teleop.coupling import SlaveCoupling

    tp = TeleopSpec.model_validate({"stabiliser": {"type": "tdpa", "drift_correction_per_s": 20.0}})
    sc = SlaveCoupling(tp, Tc, np.zeros(3))
    sc.drift[:] = [0.0, 0.0, 0.004]  # the reference 4 mm above the master's (backed away from the block)
    still = np.concatenate((np.zeros(6), [0.0]))  # master at rest, no energy sent
    for _ in range(100):
        sc.prepare(still, np.zeros(3))
    assert sc.drift[2] == pytest.approx(0.004 * (1 - 20.0 * Tc) ** 100, rel=1e-12)
    d0 = sc.drift[2]
    for _ in range(100):  # pressing on the block (F_e up), nothing received: blocked
        sc.prepare(still, np.array([0.0, 0.0, 10.0]))
    assert sc.drift[2] == pytest.approx(d0, rel=1e-12) and sc.port.W >= -1e-15
    fed = np.concatenate((np.zeros(6), [1.0]))  # 1 J received: the correction goes through
    sc.prepare(fed, np.array([0.0, 0.0, 10.0]))
    assert sc.drift[2] == pytest.approx(d0 * (1 - 20.0 * Tc), rel=1e-12)
