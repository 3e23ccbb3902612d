"""``haptic-sim impedance --docs``: docs/impedance.md and its Bode plots (docs/impedance/*.png).

The S.L.O.T.H.'s output impedance: its platform is its knob, held by the same hand, under
its Cartesian impedance controller with the reference held at home (``controller.reference``
= hold), along x and z; its Z_d is the controller's target K/jω + B (its impedance law).

Each case is a thesis scenario (the spring of spring_traj1 about its start point, and
transparency, Z_d = 0) under one controller configuration of batch/thesis_report.CONFIGS
(the full controller, the baseline tau_f alone, and the full controller without tau_d or
without tau_oss). Per case and frequency the stepped sine of :mod:`.impedance` runs three
times:

- at the page's dt (``DT``): the figures on the page (:func:`.impedance_report.report`);
- at dt/2: the halving check; a frequency whose |Z| moves by ``CONVERGED_MAG`` or more, or
  whose phase moves by ``CONVERGED_DEG`` or more, is marked not converged, with its change;
- at half the amplitude: with the harmonic ratio (harmonics 2 and 3 of F_op over its
  fundamental), the linearity check. A frequency is linear where the harmonic ratio is below
  ``LINEAR_HARMONIC`` and halving the amplitude moves Z by less than ``LINEAR_HALF``
  (relative). The summary of a case (transparency bandwidth, min Re Z, passivity, the
  residual m, b, k fit) and its plot use the linear frequencies only; the table lists every
  frequency and flags the others.

The linear prediction (impedance_report.prediction: the plant and the controller, for the
haptic interface every block of eq. 8.2 the case switches on, for the S.L.O.T.H. its
Cartesian impedance controller, linearised at the held hand's point) is given per frequency, from the operating points at dt and at dt/2 (its halving
check), and compared with the measurement extrapolated to dt -> 0, 2 Z(dt/2) - Z(dt): the
semi-implicit Euler integrator's error in Z is first order in dt (each halving halves the
change), and the linear model's plant is continuous.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from haptic_sim.config.controller import CartesianImpedanceSpec
from haptic_sim.config.scenario import load_scenario
from haptic_sim.outputs.files import write_text_atomic
from haptic_sim.paths import SCENARIOS_DIR

from .impedance import Excitation, Linearity, frequencies, measure_at
from .impedance_report import bandwidth, desired, plot, prediction, report

PAGE = "impedance.md"
FIGURES_DIR = "impedance"
#: the page's physics step [s] (its halving is checked), the hand's amplitude [m], the band [Hz]
DT, AMPLITUDE_M, F_RANGE_HZ, POINTS = 1.25e-4, 2e-3, (2.0, 100.0), 8
#: a figure is converged when halving dt moves |Z| by less than CONVERGED_MAG (relative) and
#: the phase by less than CONVERGED_DEG
CONVERGED_MAG, CONVERGED_DEG = 0.02, 2.0
#: a frequency is linear below these: harmonic ratio, relative change of Z at half the amplitude
LINEAR_HARMONIC, LINEAR_HALF = 0.05, 0.05
#: the prediction's agreement is also given where halving the amplitude moves Z by less than
#: this: the linear plant has no dry friction, whose share of the measured Z that change bounds
WELL_LINEAR = 0.01
CONFIG_NAMES = ("full", "baseline", "without tau_d", "without tau_oss")
SCENARIOS = ("spring_traj1", "transparency")


@dataclass(frozen=True)
class Case:
    """One page section: a scenario file, the label of its controller configuration, and the
    --set overrides that make it."""

    scenario: Path
    config: str
    overrides: tuple[str, ...]
    axis: str | None = None  #: the excitation's axis (None: z, not named in the label)

    @property
    def label(self) -> str:
        return f"{self.scenario.stem}, {self.config}" + (f", along {self.axis}" if self.axis else "")

    @property
    def slug(self) -> str:
        words = "".join(c if c.isalnum() else " " for c in f"{self.config} {self.axis or ''}").split()
        return "_".join([self.scenario.stem, *words])


def thesis_cases() -> list[Case]:
    """SCENARIOS x CONFIG_NAMES, each configuration's blocks switched on or off explicitly."""
    from haptic_sim.batch.thesis_report import CONFIGS
    from haptic_sim.config.controller import CONTROLLER_BLOCKS

    return [Case(SCENARIOS_DIR / "thesis" / f"{s}.yaml", c,
                 tuple(f"{path}={'true' if block in CONFIGS[c] else 'false'}"
                       for block, path in CONTROLLER_BLOCKS.items()))
            for s in SCENARIOS for c in CONFIG_NAMES]


def sloth_cases() -> list[Case]:
    """The S.L.O.T.H. under its Cartesian impedance controller, reference held, along x and z."""
    return [Case(SCENARIOS_DIR / "sloth" / "pick_place_cartesian_impedance.yaml", "reference held",
                 ("controller.reference={type: hold}",), axis) for axis in ("x", "z")]


def target(scn, freqs) -> np.ndarray | None:
    """Z_d at freqs [Hz]: the Cartesian impedance controller's K/jω + B, else the environment's
    (impedance_report.desired)."""
    if isinstance(scn.controller, CartesianImpedanceSpec):
        return scn.controller.K / (2j * np.pi * np.asarray(freqs, float)) + scn.controller.B
    return desired(scn.environment, freqs)


@dataclass(frozen=True)
class Row:
    """One frequency of a case: Z at dt and at dt/2, Z_d (None: the environment has no LTI
    law), the halving's change (|Z| relative, phase [deg]), the harmonic ratio and the
    half-amplitude change, the prediction from the points at dt and dt/2 (None: none)."""

    frequency_Hz: float
    Z: complex
    Z_fine: complex
    Zd: complex | None
    harmonic_ratio: float
    half_amplitude: float
    Zp: complex | None = None
    Zp_fine: complex | None = None

    @property
    def halving_mag(self) -> float:
        return abs(abs(self.Z_fine) / abs(self.Z) - 1.0)

    @property
    def halving_deg(self) -> float:
        return float(np.angle(self.Z_fine / self.Z, deg=True))

    @property
    def extrapolated(self) -> complex:
        """Z at dt -> 0 from the first-order error (module docstring)."""
        return 2.0 * self.Z_fine - self.Z

    @property
    def prediction_error(self) -> tuple[float, float] | None:
        """The prediction against the extrapolated Z: |Zp|/|Z| - 1 and the phase of Zp/Z [deg]."""
        if self.Zp is None:
            return None
        r = self.Zp / self.extrapolated
        return abs(r) - 1.0, float(np.angle(r, deg=True))

    @property
    def prediction_halving(self) -> tuple[float, float] | None:
        """The prediction's change from the point at dt to the point at dt/2 (|Z| relative, deg)."""
        if self.Zp is None or self.Zp_fine is None:
            return None
        r = self.Zp_fine / self.Zp
        return abs(abs(r) - 1.0), float(np.angle(r, deg=True))

    @property
    def linear(self) -> bool:
        return self.harmonic_ratio < LINEAR_HARMONIC and self.half_amplitude < LINEAR_HALF

    @property
    def converged(self) -> bool:
        return self.halving_mag < CONVERGED_MAG and abs(self.halving_deg) < CONVERGED_DEG


@dataclass(frozen=True)
class CaseResult:
    case: Case
    rows: list[Row]
    doc: dict | None  #: impedance_report.report over the linear rows (None: no linear row)
    predicted_note: str | None = None  #: why there is no prediction


def measure_case(case: Case, freqs: list[float], exc: Excitation, dt: float) -> CaseResult:
    """The three runs per frequency (module docstring) and the report of the linear ones."""
    exc = replace(exc, axis=case.axis or exc.axis)
    scn = load_scenario(case.scenario, [*case.overrides, f"rates.dt={dt!r}"])
    fine = load_scenario(case.scenario, [*case.overrides, f"rates.dt={dt / 2!r}"])
    half = replace(exc, amplitude_m=exc.amplitude_m / 2)
    rows, points = [], []
    for f in freqs:
        p, q, h = measure_at(scn, f, exc), measure_at(fine, f, exc), measure_at(scn, f, half)
        points.append(p)
        zd = target(scn, [p.frequency_Hz])
        rows.append(Row(p.frequency_Hz, p.Z, q.Z, None if zd is None else complex(zd[0]), p.harmonic_ratio,
                        abs(h.Z - p.Z) / abs(p.Z)))
    f_grid = [r.frequency_Hz for r in rows]
    Zp, note = prediction(scn, f_grid, exc.axis)
    if Zp is not None:
        Zp_fine, _ = prediction(fine, f_grid, exc.axis)
        rows = [replace(r, Zp=complex(a), Zp_fine=None if Zp_fine is None else complex(b))
                for r, a, b in zip(rows, Zp, Zp if Zp_fine is None else Zp_fine)]
    keep = [(p, r) for p, r in zip(points, rows) if r.linear]
    if not keep:
        return CaseResult(case, rows, None, note)
    mid = keep[len(keep) // 2][1]
    lin = Linearity(mid.frequency_Hz, (exc.amplitude_m, half.amplitude_m), mid.half_amplitude)
    doc = report(scn, exc.axis, [p for p, _ in keep], lin,
                 (None if Zp is None else np.array([r.Zp for _, r in keep]), note))
    if isinstance(scn.controller, CartesianImpedanceSpec):  # the controller's target, not the environment's 0
        f, Zd = np.array(doc["frequency_Hz"]), target(scn, doc["frequency_Hz"])
        doc.update(Zd_source="controller (K/jω + B)", Zd_mag_Ns_per_m=[float(v) for v in np.abs(Zd)], Zd_phase_deg=[float(v) for v in np.angle(Zd, deg=True)],
                   transparency_bandwidth_Hz=bandwidth(f, np.array([p.Z for p, _ in keep]), Zd))
    return CaseResult(case, rows, doc, note)


def _g(v, nd=4) -> str:
    return "–" if v is None else f"{v:.{nd}g}"


def case_section(res: CaseResult, figure: str | None) -> str:
    """The markdown of one case: the table, its summary and its figure."""
    lines = [f"### {res.case.label}", "",
             "| f [Hz] | \\|Z\\| [N s/m] | phase [deg] | \\|Z_d\\| [N s/m] | predicted \\|Z\\| | predicted phase "
             "| dt/2: Δ\\|Z\\| | dt/2: Δphase [deg] | harmonics | A/2: ΔZ | |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|:---|"]
    for r in res.rows:
        notes = [n for n, bad in (("not linear", not r.linear), ("not converged", not r.converged)) if bad]
        zp = ("– | –" if r.Zp is None else f"{abs(r.Zp):.4g} | {np.angle(r.Zp, deg=True):.1f}")
        lines.append(f"| {r.frequency_Hz:.4g} | {abs(r.Z):.4g} | {np.angle(r.Z, deg=True):.1f} | "
                     f"{_g(None if r.Zd is None else abs(r.Zd))} | {zp} | {100 * r.halving_mag:.2f} % | "
                     f"{r.halving_deg:+.2f} | {100 * r.harmonic_ratio:.1f} % | {100 * r.half_amplitude:.1f} % | "
                     f"{', '.join(notes)} |")
    lines.append("")
    lines.append(prediction_text(res) + "")
    lines.append("")
    d = res.doc
    if d is None:
        lines.append("No frequency of the band is linear: no summary.")
        return "\n".join(lines) + "\n"
    lo, hi = min(d["frequency_Hz"]), max(d["frequency_Hz"])
    bw = d["transparency_bandwidth_Hz"]
    bw_text = ("– (Z_d = 0)" if d["Zd_mag_Ns_per_m"] is None or not any(d["Zd_mag_Ns_per_m"])
               else f"{bw:.4g} Hz" if bw is not None else f"above {hi:.4g} Hz (within ±3 dB and ±30° over the band)")
    gaps = [f"{r.frequency_Hz:.4g}" for r in res.rows if not r.linear and lo < r.frequency_Hz < hi]
    gap_text = f", except {', '.join(gaps)} Hz" if gaps else ""
    lines.append(f"Over the linear frequencies ({lo:.4g} to {hi:.4g} Hz{gap_text}): transparency bandwidth {bw_text}; "
                 f"min Re Z = {d['min_real_Ns_per_m']:.4g} N s/m; passive: **{'yes' if d['passive'] else 'no'}**.")
    if "residual_fit" in d:
        fit = d["residual_fit"]
        what = ("Z fitted as m jω + b + k/jω (the controller's target: b = B, k = K)" if "Zd_source" in d
                else "Residual impedance (Z_d = 0) fitted as m jω + b + k/jω")
        lines.append(f"{what}: m = {fit['m_kg']:.4g} kg, "
                     f"b = {fit['b_Ns_per_m']:.4g} N s/m, k = {fit['k_N_per_m']:.4g} N/m.")
    if figure:
        lines += ["", f"![{res.case.label}]({figure})"]
    return "\n".join(lines) + "\n"


def _worst(rows, key) -> tuple[float, float]:
    """The largest |relative| and |phase| of key(row) over rows that have it."""
    vals = [key(r) for r in rows if key(r) is not None]
    return max((abs(m) for m, _ in vals), default=0.0), max((abs(d) for _, d in vals), default=0.0)


def prediction_agreement(rows) -> str:
    """The prediction's worst agreement with the extrapolated measurement over the linear rows
    that have one, and over those where halving the amplitude moves Z by less than WELL_LINEAR."""
    lin = [r for r in rows if r.linear and r.Zp is not None]
    em, ed = _worst(lin, lambda r: r.prediction_error)
    wm, wd = _worst([r for r in lin if r.half_amplitude < WELL_LINEAR], lambda r: r.prediction_error)
    return (f"within {100 * em:.2f} % in |Z| and {ed:.2f}° in phase ({100 * wm:.2f} % and {wd:.2f}° where halving "
            f"the amplitude moves Z by less than {100 * WELL_LINEAR:g} %)")


def prediction_text(res: CaseResult) -> str:
    """A case's line on its prediction: its agreement with the extrapolated measurement, and
    its own change on halving dt."""
    lin = [r for r in res.rows if r.linear and r.Zp is not None]
    if not lin:
        return f"Prediction: none ({res.predicted_note})." if res.predicted_note else "Prediction: none."
    hm, hd = _worst(lin, lambda r: r.prediction_halving)
    return (f"Prediction against the measurement extrapolated in dt (2 Z(dt/2) − Z(dt)), over the linear "
            f"frequencies: {prediction_agreement(lin)}; the operating point at dt/2 moves it by at most "
            f"{100 * hm:.3f} % and {hd:.3f}°.")


def page_text(results: list[CaseResult], dt: float, exc: Excitation, figures: dict[str, str]) -> str:
    rows = [r for res in results for r in res.rows]
    lin = [r for r in rows if r.linear]
    worst_mag = max((r.halving_mag for r in lin), default=0.0)
    worst_deg = max((abs(r.halving_deg) for r in lin), default=0.0)
    unconverged = [(res.case.label, r) for res in results for r in res.rows if r.linear and not r.converged]
    nonlinear = sorted({f"{r.frequency_Hz:.3g}" for r in rows if not r.linear}, key=float)
    phm, phd = _worst(lin, lambda r: r.prediction_halving)
    head = [
        "# Rendered impedance of the haptic interface, output impedance of the S.L.O.T.H.",
        "",
        "Generated by `haptic-sim impedance --docs` (haptic_sim/analysis/impedance_page.py); do not edit.",
        "",
        "Z(jω) = F_op(jω)/V(jω) at the knob, measured by a stepped sine of the operator's hand "
        f"(amplitude {exc.amplitude_m * 1e3:g} mm; along z unless the case says otherwise) about the scenario's "
        "start point, under the scenario's controller and environment (haptic_sim/analysis/impedance.py; "
        "`haptic-sim impedance` for one scenario). F_op is the hand's force on the knob (eq. 8.6): what the "
        "operator feels. Z_d is the environment's: K/jω for the spring of spring_traj1, 0 for transparency.",
        "",
        "The S.L.O.T.H.'s platform is its knob: the same hand holds it, under its Cartesian impedance controller "
        "(scenarios/sloth/pick_place_cartesian_impedance.yaml) with the reference held at home "
        "(`controller.reference={type: hold}`). Its Z_d is the controller's target K/jω + B.",
        "",
        "## How far the figures hold",
        "",
        f"- **Step**: every figure is measured at dt = {dt * 1e6:g} µs (Tc as in the scenarios) and again at "
        f"dt = {dt * 0.5e6:g} µs. Over the linear frequencies the largest change on halving is "
        f"{100 * worst_mag:.2f} % in |Z| and {worst_deg:.2f}° in phase (converged: below "
        f"{100 * CONVERGED_MAG:g} % and {CONVERGED_DEG:g}°).",
    ]
    if unconverged:
        head.append("  Not converged (the change on halving given in its row): "
                    + "; ".join(f"{label} at {r.frequency_Hz:.3g} Hz" for label, r in unconverged) + ".")
    else:
        head.append("  Every linear figure is converged.")
    head += [
        f"- **Linearity**: a frequency is linear where harmonics 2 and 3 of F_op stay below "
        f"{100 * LINEAR_HARMONIC:g} % of its fundamental and halving the amplitude moves Z by less than "
        f"{100 * LINEAR_HALF:g} %. The summaries and the plots use the linear frequencies only; the tables "
        "flag the others. "
        + (f"Not linear in some case: {', '.join(nonlinear)} Hz." if nonlinear
           else "Every frequency of the band is linear."),
        "- Transparency bandwidth: the lowest frequency where |Z/Z_d| leaves ±3 dB or its phase leaves ±30°. "
        "Passive: Re Z ≥ 0 over the linear frequencies.",
        "- **Prediction**: the linear sampled-data loop's Z (haptic_sim/analysis/impedance_prediction.py): the "
        "plant and the controller, every block of eq. 8.2 the case switches on (analysis/controller_words.py), "
        "or the S.L.O.T.H.'s Cartesian impedance controller with its velocity filter (analysis/slave_loop.py), "
        "linearised with the hand held at the start point after the excitation's start-up, at dt and again at "
        "dt/2. It is compared with the measurement extrapolated to dt → 0, 2 Z(dt/2) − Z(dt) (the integrator's "
        "error in Z is first order in dt; the linear plant is continuous). Over the linear frequencies of every "
        f"predicted case: {prediction_agreement(lin)}; halving dt moves the prediction by at most "
        f"{100 * phm:.3f} % and {phd:.3f}°. The linear plant has no dry friction: where the measurement depends "
        "on the amplitude, the prediction is its small-amplitude limit.",
        "",
        "## Cases",
        "",
    ]
    body = [case_section(res, figures.get(res.case.slug)) for res in results]
    return "\n".join(head) + "\n" + "\n".join(body)


def write_page(docs_dir: Path, cases: list[Case] | None = None, freqs: list[float] | None = None,
               exc: Excitation | None = None, dt: float = DT, log=print) -> Path:
    """Measure every case and write docs_dir/PAGE with its plots in docs_dir/FIGURES_DIR."""
    exc = exc or Excitation(amplitude_m=AMPLITUDE_M)
    cases = [*thesis_cases(), *sloth_cases()] if cases is None else cases
    if freqs is None:
        Tc = load_scenario(cases[0].scenario, cases[0].overrides).rates.Tc
        freqs = frequencies(*F_RANGE_HZ, POINTS, Tc, exc.window_s)
    results, figures = [], {}
    fig_dir = docs_dir / FIGURES_DIR
    fig_dir.mkdir(parents=True, exist_ok=True)
    for case in cases:
        log(f"impedance: {case.label}")
        res = measure_case(case, freqs, exc, dt)
        results.append(res)
        if res.doc is not None:
            plot({**res.doc, "scenario": res.case.label}, fig_dir / f"{case.slug}.png")
            figures[case.slug] = f"{FIGURES_DIR}/{case.slug}.png"
    page = docs_dir / PAGE
    write_text_atomic(page, page_text(results, dt, exc, figures))
    return page

