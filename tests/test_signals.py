"""The log schema (haptic_sim.signals): every column a run logs is a declared signal, and the
unit it declares is the one its column's name ends in."""
import pytest

from haptic_sim import signals as S
from haptic_sim.config.scenario import load_scenario
from haptic_sim.controllers.terms import NAMES as TERM_NAMES
from haptic_sim.paths import REPO_ROOT

MISNAMED = {"age_ms_fwd_s": "ms", "age_ms_back_s": "ms"}
"""Columns whose name ends in another unit than their values': the channel's packet ages are
logged in ms under names ending in _s (renaming them changes the timeseries)."""


def _suffix(column: str) -> str:
    """The unit suffix the column's name ends in: the longest of UNIT_SUFFIX's ("": none)."""
    return max((s for s in S.UNIT_SUFFIX.values() if s and column.endswith(s)), key=len, default="")


def _unit_of_name(column: str) -> str:
    return next(u for u, s in S.UNIT_SUFFIX.items() if s == _suffix(column))


def _sample_index(signal: S.Signal):
    return signal.indices(4)[-1]


@pytest.mark.parametrize("signal", S.SIGNALS, ids=lambda s: s.template)
def test_each_signal_declares_the_unit_its_name_ends_in(signal):
    column = signal.column(_sample_index(signal))
    assert signal.unit in S.UNIT_SUFFIX
    assert signal.meaning and "\n" not in signal.meaning
    if column not in MISNAMED:  # those: test_the_misnamed_columns_are_still_misnamed
        assert _unit_of_name(column) == signal.unit, f"{column}: in {signal.unit}, named in {_unit_of_name(column)}"


def test_the_misnamed_columns_are_still_misnamed():
    """Once a column of MISNAMED is renamed (or logged in its name's unit), it leaves the list."""
    for column, unit in MISNAMED.items():
        c = S.parse(column)
        assert c is not None and c.signal.unit == unit != _unit_of_name(column)


def test_each_column_has_one_signal_and_parses_back():
    """Every column of every signal matches its own template only, with its axis or index,
    and its entity path has the same index."""
    for signal in S.SIGNALS:
        for i in signal.indices(4):
            column = signal.column(i)
            assert S.parse(column) == (signal, i, False), column
            assert S.parse(S.slave_column(column)) == (signal, i, True)
            assert sum(1 for p, _ in S._PATTERNS if p.match(column)) == 1, column
            if i is not None:
                assert str(i) in signal.path(i).removeprefix("/signals/").split("/")[-1], signal.entity
    assert len({s.template for s in S.SIGNALS}) == len(S.SIGNALS)
    assert len({s.entity for s in S.SIGNALS}) == len(S.SIGNALS)
    assert S.parse("no_such_signal_N") is None


def test_the_terms_of_eq_8_2_are_declared_per_motor_in_newton_metres():
    assert tuple(S.TERMS) == TERM_NAMES
    assert all(s.unit == "N m" and s.shape == "k = 1..n" for s in S.TERMS.values())


def _run_log(path: str):
    scn = load_scenario(REPO_ROOT / "scenarios" / path, ["duration=0.05", "logging.rrd=false"])
    if scn.teleop is not None:
        from haptic_sim.teleop.loop import simulate_teleop

        return simulate_teleop(scn).log
    from haptic_sim.cosim import simulate

    return simulate(scn).log


@pytest.mark.parametrize("path", ["default.yaml", "method9_ict.yaml", "one_dof/wall.yaml", "sloth/pick_place.yaml",
                                  "teleop/contact.yaml"])
def test_every_column_of_a_run_is_declared_with_its_unit(path):
    """A short run of each device and kind: each column of its log is a declared signal's,
    whose unit the column's name ends in; no column twice."""
    log = _run_log(path)
    assert log.n > 1 and len(set(log.columns)) == len(log.columns)
    undeclared = [c for c in log.columns if S.parse(c) is None]
    assert not undeclared, f"columns the schema does not declare: {undeclared}"
    wrong = [(c, S.parse(c).signal.unit, _unit_of_name(c)) for c in log.columns
             if c not in MISNAMED and S.parse(c).signal.unit != _unit_of_name(c)]
    assert not wrong, f"(column, declared unit, unit of its name): {wrong}"
