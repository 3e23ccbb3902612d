"""The measured impedance (:mod:`.impedance`) against the desired and the predicted one:
DIR/impedance.json and DIR/impedance.png (``haptic-sim impedance``).

- Z_d(jω), the environment's: spring K/jω, damper B, wall K/jω + B (inside it), none 0; an
  obstacle's law is not LTI: no Z_d.
- The prediction, for the 1-DOF rig's ``virtual_wall`` controller (:mod:`.closed_loop`): the
  plant linearised at the operating point (:mod:`.linearize`, inputs i_ref and F_op, outputs
  theta_mot and P) and the wall's discrete law C(z) at z = e^{jωT}, the references held by
  the ZOH (1 - e^{-jωT})/(jωT) after the loop's delay tau. With c = ZOH e^{-jωtau} C:

      i_ref = c theta,  theta = G_θi i_ref + G_θF F_op,  P = G_Pi i_ref + G_PF F_op,
      Z = F_op / (jω P) = 1 / (jω (G_PF + G_Pi c G_θF / (1 - c G_θi))),

  the fundamental of the sampled-data loop; its aliases (at k/T ± f) feed back through the
  mass' admittance, O(K / (m (2π/T)²)) of the spring's term. The haptic interface's
  impedance controller, every block of eq. 8.2 switched on or off, and the S.L.O.T.H.'s
  Cartesian impedance controller: the same loop in three axes with the hand
  (:mod:`.impedance_prediction`). Other controllers, or a point whose
  linearisation is refused: no prediction (null, and ``predicted_note`` says why).
- transparency_bandwidth_Hz: the lowest frequency where |Z/Z_d| leaves ±3 dB or the phase of
  Z/Z_d leaves ±30° (null: it stays within over the band, or there is no Z_d ≠ 0).
- Z_d = 0: the residual impedance fitted as m jω + b + k/jω (least squares over Re and Im).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from haptic_sim import signals as S
from haptic_sim.config.controller import CartesianImpedanceSpec, ImpedanceControllerSpec, VirtualWallSpec
from haptic_sim.config.scenario import ScenarioError

from .impedance import Linearity, Point

#: the transparency band's limits: magnitude [dB], phase [deg]
BAND_DB, BAND_DEG = 3.0, 30.0


def desired(environment, freqs) -> np.ndarray | None:
    """Z_d(jω) of the scenario's environment section at freqs [Hz] (module docstring)."""
    s = 2j * np.pi * np.asarray(freqs, float)
    kind = environment.type
    if kind == "spring":
        return environment.K / s
    if kind == "damper":
        return np.full(len(s), complex(environment.B))
    if kind == "wall":
        return environment.K / s + environment.B
    if kind == "none":
        return np.zeros(len(s), complex)
    return None


def predicted(scn, freqs, axis: str) -> np.ndarray | None:
    """The linear sampled-data loop's Z along axis at freqs [Hz] (module docstring), or None for a
    controller other than virtual_wall, impedance and cartesian_impedance; a refused linearisation is a ScenarioError."""
    if isinstance(scn.controller, (ImpedanceControllerSpec, CartesianImpedanceSpec)):
        from .impedance_prediction import predicted_impedance

        return predicted_impedance(scn, freqs, axis)
    if not isinstance(scn.controller, VirtualWallSpec):
        return None
    import control

    from .closed_loop import virtual_wall, wall_law
    from .linearize import plant_at
    from .operating_point import operating_point

    op = operating_point(scn)
    plant = plant_at(op)
    Cd = virtual_wall(op, wall_law(op))
    G = control.ss(plant.A, plant.B, plant.C, plant.D)
    T = op.Tc
    outs, ins = list(plant.output_names), list(plant.input_names)
    i_th, i_P = outs.index(Cd.input_labels[0]), outs.index(S.P.column(axis))
    j_i, j_F = ins.index(Cd.output_labels[0]), ins.index(S.F_OP.column(axis))
    out = []
    for f in freqs:
        w = 2.0 * np.pi * f
        g = np.asarray(G(1j * w))  # outputs x inputs
        zoh = (1.0 - np.exp(-1j * w * T)) / (1j * w * T)
        c = zoh * np.exp(-1j * w * op.delay_s) * complex(np.asarray(Cd(np.exp(1j * w * T))).squeeze())
        g_thi, g_thF, g_Pi, g_PF = g[i_th, j_i], g[i_th, j_F], g[i_P, j_i], g[i_P, j_F]
        out.append(1.0 / (1j * w * (g_PF + g_Pi * c * g_thF / (1.0 - c * g_thi))))
    return np.array(out)


def prediction(scn, freqs, axis: str) -> tuple[np.ndarray | None, str | None]:
    """:func:`predicted`, or (None, the reason) where the linearisation is refused or the
    controller has none."""
    try:
        Z = predicted(scn, freqs, axis)
    except ScenarioError as exc:
        return None, f"not predicted: {exc}"
    return Z, None if Z is not None else f"not predicted: no linearisation of the {scn.controller.type} controller"


def bandwidth(freqs, Z, Zd) -> float | None:
    """transparency_bandwidth_Hz (module docstring)."""
    if Zd is None or not np.all(np.abs(Zd) > 0):
        return None
    r = Z / Zd
    off = (np.abs(20 * np.log10(np.abs(r))) > BAND_DB) | (np.abs(np.angle(r, deg=True)) > BAND_DEG)
    return float(np.asarray(freqs)[np.argmax(off)]) if off.any() else None


def fit_mbk(freqs, Z) -> dict:
    """Least squares of Z = m jω + b + k/jω over Re and Im: m [kg], b [N·s/m], k [N/m]."""
    w = 2.0 * np.pi * np.asarray(freqs, float)
    one, zero = np.ones_like(w), np.zeros_like(w)
    A = np.vstack([np.column_stack([zero, one, zero]), np.column_stack([w, zero, -1.0 / w])])
    (m, b, k), *_ = np.linalg.lstsq(A, np.concatenate([Z.real, Z.imag]), rcond=None)
    return {"m_kg": float(m), "b_Ns_per_m": float(b), "k_N_per_m": float(k)}


def _mag_phase(Z):
    return (None, None) if Z is None else ([float(v) for v in np.abs(Z)], [float(v) for v in np.angle(Z, deg=True)])


def report(scn, axis: str, points: list[Point], lin: Linearity, precomputed=None) -> dict:
    """The JSON document of DIR/impedance.json; ``precomputed``: :func:`prediction`'s answer at
    the points' frequencies, where the caller has it."""
    f = np.array([p.frequency_Hz for p in points])
    Z = np.array([p.Z for p in points])
    Zp, note = prediction(scn, f, axis) if precomputed is None else precomputed
    Zd = desired(scn.environment, f)
    (zm, zp), (dm, dp), (pm, pp) = _mag_phase(Z), _mag_phase(Zd), _mag_phase(Zp)
    doc = {"scenario": scn.name, "axis": axis, "force": "F_op (the hand's force on the knob, eq. 8.6)",
           "frequency_Hz": [float(v) for v in f], "Z_mag_Ns_per_m": zm, "Z_phase_deg": zp,
           "Zd_mag_Ns_per_m": dm, "Zd_phase_deg": dp, "predicted_mag_Ns_per_m": pm, "predicted_phase_deg": pp,
           "predicted_note": note,
           "transparency_bandwidth_Hz": bandwidth(f, Z, Zd), "min_real_Ns_per_m": float(Z.real.min()),
           "passive": bool(Z.real.min() >= 0.0),
           "harmonic_ratio": [float(p.harmonic_ratio) for p in points],
           "linearity": {"frequency_Hz": lin.frequency_Hz, "amplitudes_m": list(lin.amplitudes_m),
                         "relative_difference": lin.relative_difference}}
    if scn.environment.type == "none":
        doc["residual_fit"] = fit_mbk(f, Z)
    return doc


def plot(doc: dict, path: Path) -> None:
    """The Bode plot of Z, Z_d and the prediction (outputs.raster), against log10 f."""
    from haptic_sim.outputs.raster import Figure, grid

    fig = Figure(900, 700)
    slot = grid(2, 1, 0.1, 0.95, 0.08, 0.9, 0.0, 0.35)
    mag, ph = fig.panel(slot(0, 1, 0, 1)), fig.panel(slot(1, 2, 0, 1))
    x = np.log10(doc["frequency_Hz"])
    for key, label, color, ls in (("Z", "measured Z", "C0", "-"), ("Zd", "desired Z_d", "C1", "--"),
                                  ("predicted", "linear prediction", "C2", ":")):
        m, p = doc[f"{key}_mag_Ns_per_m"], doc[f"{key}_phase_deg"]
        if m is None or not np.all(np.asarray(m) > 0):
            continue
        mag.plot(x, 20 * np.log10(m), label=label, color=color, ls=ls, lw=1.5)
        ph.plot(x, p, label=label, color=color, ls=ls, lw=1.5)
    mag.set_ylabel("|Z| [dB re 1 N s/m]")
    ph.set_ylabel("phase [deg]")
    ph.set_xlabel("log10 f [Hz]")
    mag.legend()
    fig.suptitle(f"rendered impedance of {doc['scenario']} along {doc['axis']}")
    fig.save_png(path)


def write(doc: dict, out: Path) -> list[Path]:
    """DIR/impedance.json and DIR/impedance.png."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "impedance.json").write_text(json.dumps(doc, indent=2) + "\n")
    plot(doc, out / "impedance.png")
    return [out / "impedance.json", out / "impedance.png"]


def format_table(doc: dict) -> str:
    lines = [f"{'f [Hz]':>9} {'|Z| [N s/m]':>12} {'phase [deg]':>12} {'|Z_d|':>10} {'predicted':>10} {'phase':>8}"]
    for i, f in enumerate(doc["frequency_Hz"]):
        zd = "-" if doc["Zd_mag_Ns_per_m"] is None else f"{doc['Zd_mag_Ns_per_m'][i]:.4g}"
        pm = "-" if doc["predicted_mag_Ns_per_m"] is None else f"{doc['predicted_mag_Ns_per_m'][i]:.5g}"
        pp = "-" if doc["predicted_phase_deg"] is None else f"{doc['predicted_phase_deg'][i]:.2f}"
        lines.append(f"{f:9.4g} {doc['Z_mag_Ns_per_m'][i]:12.5g} {doc['Z_phase_deg'][i]:12.2f} {zd:>10} "
                     f"{pm:>10} {pp:>8}")
    lin = doc["linearity"]
    lines.append(f"passive: {doc['passive']} (min Re Z = {doc['min_real_Ns_per_m']:.4g} N s/m); transparency "
                 f"bandwidth: {doc['transparency_bandwidth_Hz']} Hz; linearity at {lin['frequency_Hz']:.4g} Hz: "
                 f"half the amplitude moves Z by {100 * lin['relative_difference']:.3g} %")
    if doc.get("predicted_note"):
        lines.append(doc["predicted_note"])
    if "residual_fit" in doc:
        r = doc["residual_fit"]
        lines.append(f"residual: m = {r['m_kg']:.4g} kg, b = {r['b_Ns_per_m']:.4g} N s/m, k = {r['k_N_per_m']:.4g} N/m")
    return "\n".join(lines)
