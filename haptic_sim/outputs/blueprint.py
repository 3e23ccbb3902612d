"""The layout a run's Rerun recording opens with: the panels of report.png, interactive.

- **mechanism**: the device in 3D (``/mechanism/**``) with the hand reference, the
  end-effector point and the force arrows (``/world/**``);
- **forces**: desired and measured force per axis, and the error F_d - F_m per axis;
- **motor torques**: tau_m per motor between ±C_nom and ±C_max (the ratings, drawn as
  constant series ``/ratings/motor/<k>/...``, see :func:`ratings_series`);
- **eq. 8.2**: tau_f, tau_d, tau_oss, tau_n per motor;
- **θm and ICT**: the median-base angle and the inverse condition number of J;
- **tracking** (a position-controlled device, whose log has ``P_ref_*``, as report.png's
  tracking figure): the platform against its reference, the tracking error, the motor
  speeds, the closure gap and tilt;
- **all signals**: every ``/signals/...`` series, for what the panels leave out.

A panel whose series the log lacks is left out (a controller without F_d, a device
without theta_m). The entity paths are those of :mod:`haptic_sim.outputs.entities`.
"""
from __future__ import annotations

import rerun.blueprint as rrb

from haptic_sim import signals as S
from haptic_sim.controllers.terms import NAMES as TERMS
from haptic_sim.outputs.entities import rating_path, signal_path
from haptic_sim.signals import AXES

RATINGS = (("C_nom", "nominal"), ("C_max", "peak"))
"""Motor ratings drawn on the torque panels: field of MotorParams, entity name."""


def n_motors(columns) -> int:
    """Motors of a log: the columns of its motor torque tau_m."""
    return sum(1 for c in columns if (p := S.parse(c)) is not None and p.signal is S.TAU_M and not p.slave)


def _series(columns, names) -> list[str]:
    have = set(columns)
    return [signal_path(c) for c in names if c in have]


def _plot(name: str, paths: list[str]) -> rrb.TimeSeriesView | None:
    return rrb.TimeSeriesView(name=name, origin="/", contents=paths) if paths else None


def _keep(views) -> list:
    return [v for v in views if v is not None]


def build_blueprint(columns, ratings: bool = False) -> rrb.Blueprint:
    """The blueprint of a recording of a log with ``columns`` (``ratings``: the recording
    carries the motor ratings series)."""
    cols = list(columns)
    forces = _keep(_plot(f"force {a}", _series(cols, [S.F_D.column(a), S.F_M.column(a)])) for a in AXES)
    errors = _keep(_plot(f"force error {a} = F_d - F_m", _series(cols, [S.F_ERR.column(a)])) for a in AXES)
    n = n_motors(cols)
    torques = _keep(_plot(f"motor {k} torque", _series(cols, [S.TAU_M.column(k)])
                          + ([rating_path(k, name, s) for _, name in RATINGS for s in ("pos", "neg")]
                             if ratings else []))
                    for k in range(1, n + 1))
    terms = _keep(_plot(f"motor {k}: terms of eq. 8.2", _series(cols, [S.TERMS[t].column(k) for t in TERMS]))
                  for k in range(1, n + 1))
    posture = _keep([_plot("median-base angle θm [rad]", _series(cols, [S.THETA_M.column()])),
                     _plot("inverse condition number of J (ICT)", _series(cols, [S.ICT.column()]))])
    tabs = []
    if S.P_REF.column("x") in cols:  # a position-controlled device: report.png's tracking panels first
        platform = _keep(_plot(f"platform {a}", _series(cols, [S.P_REF.column(a), S.P.column(a)])) for a in AXES)
        track = _keep(_plot(f"tracking error {a}", _series(cols, [S.TRACK_ERR_AXES.column(a)])) for a in AXES)
        speeds = _keep(_plot(f"motor {k} speed", _series(cols, [S.OMEGA_MOT.column(k)])) for k in range(1, n + 1))
        closure = _keep([_plot("closure and tilt", _series(cols, [S.EQ_GAP.column(), S.TILT.column()]))])
        tabs.append(rrb.Vertical(*_keep([rrb.Horizontal(*platform) if platform else None,
                                         rrb.Horizontal(*track) if track else None,
                                         rrb.Horizontal(*speeds, *closure) if speeds or closure else None]),
                                 name="tracking"))
    if forces or errors:
        tabs.append(rrb.Vertical(*_keep([rrb.Horizontal(*forces) if forces else None,
                                         rrb.Horizontal(*errors) if errors else None]), name="forces"))
    if torques:
        tabs.append(rrb.Grid(*torques, name="motor torques"))
    if terms:
        tabs.append(rrb.Grid(*terms, name="eq. 8.2"))
    if posture:
        tabs.append(rrb.Vertical(*posture, name="θm and ICT"))
    tabs.append(rrb.TimeSeriesView(name="all signals", origin="/signals"))
    scene = rrb.Spatial3DView(name="mechanism", origin="/", contents=["/mechanism/**", "/world/**"])
    return rrb.Blueprint(rrb.Horizontal(scene, rrb.Tabs(*tabs), column_shares=[2, 3]),
                         rrb.TimePanel(state="expanded"), collapse_panels=False)
