"""Names of the entities in a run's Rerun recording (haptic_sim.outputs.recording writes
them, haptic_sim.outputs.blueprint lays them out)."""
from __future__ import annotations

from haptic_sim.signals import parse


def signal_path(column: str) -> str:
    """Entity path of a scalar column: the one its signal declares (haptic_sim.signals), e.g.
    ``F_m_x_N`` -> ``/signals/force/measured/x``, ``tau_f_2_Nm`` -> ``/signals/motor/tau_f/2``;
    ``/signals/<column>`` for a column the schema does not declare."""
    c = parse(column)
    if c is None or c.slave:
        return f"/signals/{column}"
    return c.signal.path(c.index)


def rating_path(k: int, name: str, sign: str) -> str:
    """``/ratings/motor/<k>/<nominal|peak>_<pos|neg>``: a constant series at ±rating."""
    return f"/ratings/motor/{k}/{name}_{sign}"
