"""The thesis' qualitative claims about the ch. 4 comparison (§4.7.1-4.7.4; REDUNDANCY.md §4.3
and §8.6) checked one by one on the study's rows, and the §4.8 experiment.

Each check reads the rows of the four thesis trajectories, trajectory 2 being ``sine_fast`` (the
ch. 4 value, 10 Hz) or ``sine_fast_5hz`` (the ch. 8 value), and returns a :class:`Claim`: holds or
not, with the figures it rests on. A motor's load is its index over its limit of Fig. 2.10
(CRMS / C_nom, CMAX / C_max), so that motor 4 and the Delta's motors compare.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .indices import C_MAX_NM, C_NOM_NM, W_MAX_RPM

#: what "close to unity" is read as for the ICT mean, and "close to the nominal torque" for
#: CRMS (within this share of C_nom, either side)
ICT_NEAR_ONE = 0.9
CRMS_NEAR_NOMINAL = 0.15


@dataclass(frozen=True)
class Claim:
    text: str  #: the thesis' claim, in the spec's words
    where: str  #: the thesis' section
    holds: bool
    evidence: str  #: the figures it rests on


def thesis_trajectories(fast: str) -> tuple[str, str, str, str]:
    """Trajectories 1-4 of §4.7 with trajectory 2 read as ``fast``."""
    return ("sine_1hz", fast, "hold", "helix")


def _table(rows):
    return {(r["method"], r["trajectory"]): r for r in rows}


def _load(r, key, limits) -> np.ndarray:
    return np.asarray(r[key], float) / np.asarray(limits)


def _fmt(x) -> str:
    return f"{x:.3g}"


def check(rows, fast: str = "sine_fast") -> list[Claim]:
    """Every claim on ``rows`` (the study's, methods 1-9 on the thesis trajectories)."""
    T = _table(rows)
    trajs = thesis_trajectories(fast)
    methods = sorted({m for m, t in T if t in trajs})
    t1, t2 = trajs[0], trajs[1]

    def col(key, traj, f=lambda v: v):
        return {m: f(T[m, traj][key]) for m in methods}

    out = []
    means = [T[m, t]["ict_mean"] for m in methods for t in trajs]
    out.append(Claim("All nine methods give a mean ICT close to unity on all trajectories", "§4.7.1",
                     min(means) >= ICT_NEAR_ONE, f"ICT mean {_fmt(min(means))}-{_fmt(max(means))} "
                     f"(read as >= {ICT_NEAR_ONE})"))
    worst = {m: max(trajs, key=lambda t: T[m, t]["ict_std"]) for m in methods}
    out.append(Claim("Trajectory 1 has the largest ICT standard deviation for every method", "§4.7.1",
                     all(w == t1 for w in worst.values()),
                     "largest per method: " + ", ".join(f"{m}: {w}" for m, w in worst.items())))
    higher = [m for m in methods if T[m, t2]["ict_mean"] > T[m, t1]["ict_mean"]
              and T[m, t2]["ict_std"] < 0.5 * T[m, t1]["ict_std"]]
    out.append(Claim("Trajectory 2 has a higher ICT and a much lower ICT standard deviation than trajectory 1",
                     "§4.7.1 (A-46)", len(higher) == len(methods),
                     f"higher mean and less than half the std for methods {higher} (of {methods})"))
    best_std = {t: min(methods, key=lambda m: T[m, t]["ict_std"]) for t in trajs}
    out.append(Claim("Methods 1-3 have the smallest ICT standard deviation", "§4.7.1",
                     all(b in (1, 2, 3) for b in best_std.values()),
                     "smallest per trajectory: " + ", ".join(f"{t}: method {b} ({_fmt(T[b, t]['ict_std'])})"
                                                             for t, b in best_std.items())))
    best_mean = {t: max(methods, key=lambda m: T[m, t]["ict_mean"]) for t in trajs}
    out.append(Claim("Methods 1, 4 and 7, which optimise the ICT directly, give the best ICT", "§4.7.1",
                     all(b in (1, 4, 7) for b in best_mean.values()),
                     "highest mean per trajectory: " + ", ".join(f"{t}: method {b}" for t, b in best_mean.items())))
    if {7, 8, 9} <= set(methods):
        between = {t: min(T[7, t]["ict_mean"], T[8, t]["ict_mean"]) - 1e-9 <= T[9, t]["ict_mean"]
                   <= max(T[7, t]["ict_mean"], T[8, t]["ict_mean"]) + 1e-9 for t in trajs}
        out.append(Claim("Method 9's ICT lies between those of methods 7 and 8", "§4.7.1", all(between.values()),
                         ", ".join(f"{t}: 7 {_fmt(T[7, t]['ict_mean'])}, 9 {_fmt(T[9, t]['ict_mean'])}, "
                                   f"8 {_fmt(T[8, t]['ict_mean'])}" for t in trajs)))
    crms = {(m, t): _load(T[m, t], "crms_Nm", C_NOM_NM) for m in methods for t in trajs}
    top = max(crms, key=lambda k: crms[k].max())
    out.append(Claim("All motors stay within C_nom (CRMS) for all trajectories and methods", "§4.7.2",
                     all(v.max() <= 1.0 for v in crms.values()),
                     f"largest CRMS/C_nom {_fmt(crms[top].max())} (method {top[0]}, {top[1]}, motor "
                     f"{int(crms[top].argmax()) + 1})"))
    others = [t for t in trajs if t != t2]
    m4_top = {t: sum(int(np.argmax(T[m, t]["crms_Nm"])) == 3 for m in methods) for t in trajs}
    out.append(Claim("Motor 4 has the highest CRMS except on trajectory 2", "§4.7.2",
                     all(m4_top[t] == len(methods) for t in others) and m4_top[t2] < len(methods),
                     "methods whose motor 4 has the highest CRMS (of the Nm values): "
                     + ", ".join(f"{t}: {n}/{len(methods)}" for t, n in m4_top.items())))
    low = [m for m in methods if m <= 6]
    near = {m: crms[m, t2].max() for m in low}
    out.append(Claim("On trajectory 2 the CRMS of methods 1-6 is close to the nominal torque", "§4.7.2",
                     bool(near) and all(abs(v - 1.0) <= CRMS_NEAR_NOMINAL for v in near.values()),
                     "largest CRMS/C_nom on " + t2 + ": " + ", ".join(f"{m}: {_fmt(v)}" for m, v in near.items())
                     + f" (read as within {CRMS_NEAR_NOMINAL:.0%} of 1)"))
    t2load = {m: crms[m, t2].max() for m in methods}
    out.append(Claim("Methods 7-9 have a much lower CRMS than methods 1-6 on trajectory 2", "§4.7.2",
                     max(t2load[m] for m in methods if m >= 7) < min(t2load[m] for m in methods if m <= 6),
                     "largest CRMS/C_nom on " + t2 + ": " + ", ".join(f"{m}: {_fmt(v)}" for m, v in t2load.items())))
    seven_eight = {t: (crms[7, t].max(), crms[8, t].max()) for t in trajs}
    out.append(Claim("Method 7's CRMS is higher than method 8's", "§4.7.2",
                     all(a > b for a, b in seven_eight.values()),
                     ", ".join(f"{t}: 7 {_fmt(a)}, 8 {_fmt(b)}" for t, (a, b) in seven_eight.items())))
    two_best = {t: sorted(methods, key=lambda m: crms[m, t].max())[:2] for t in trajs}
    out.append(Claim("Methods 8 and 9 have the lowest CRMS", "§4.7.2",
                     all(set(b) == {8, 9} for b in two_best.values()),
                     "two lowest largest-CRMS/C_nom per trajectory: "
                     + ", ".join(f"{t}: {b}" for t, b in two_best.items())))
    cmax = {(m, t): _load(T[m, t], "cmax_Nm", C_MAX_NM) for m in methods for t in trajs}
    ctop = max(cmax, key=lambda k: cmax[k].max())
    out.append(Claim("CMAX is always within the peak torque", "§4.7.3", all(v.max() <= 1.0 for v in cmax.values()),
                     f"largest CMAX/C_max {_fmt(cmax[ctop].max())} (method {ctop[0]}, {ctop[1]})"))
    most = {m: max(trajs, key=lambda t: cmax[m, t].max()) for m in methods}
    out.append(Claim("Trajectory 2 demands the most peak torque", "§4.7.3", all(t == t2 for t in most.values()),
                     "highest CMAX/C_max per method: " + ", ".join(f"{m}: {t}" for m, t in most.items())))
    cbest = {t: sorted(methods, key=lambda m: cmax[m, t].max())[:2] for t in trajs}
    out.append(Claim("Methods 8 and 9 have the lowest CMAX", "§4.7.3", all(set(b) == {8, 9} for b in cbest.values()),
                     "two lowest largest-CMAX/C_max per trajectory: "
                     + ", ".join(f"{t}: {b}" for t, b in cbest.items())))
    wmax = {(m, t): _load(T[m, t], "wmax_rpm", W_MAX_RPM).max() for m in methods for t in trajs}
    wtop = max(wmax, key=wmax.get)
    out.append(Claim("All methods and trajectories stay within the rated speeds", "§4.7.4",
                     all(v <= 1.0 for v in wmax.values()),
                     f"largest WMAX/rated speed {_fmt(wmax[wtop])} (method {wtop[0]}, {wtop[1]})"))
    return out


def about_trajectory_2(claims: list[Claim]) -> list[Claim]:
    """The claims that single out trajectory 2: the ones that tell its two readings apart."""
    return [c for c in claims if "trajectory 2" in c.text.lower()]


def fast_reading(rows, readings=("sine_fast", "sine_fast_5hz")) -> dict[str, int]:
    """How many of the trajectory-2 claims hold with each reading of trajectory 2."""
    return {f: sum(c.holds for c in about_trajectory_2(check(rows, f))) for f in readings}
