"""Compare an MJCF text with the text its generator writes now, to round-off: the same
elements, attributes and strings, and every number within 1e-12 of its attribute's largest
(the models are checked against their analytic kinematics and dynamics to 1e-9). The
generators write full precision (repr), whose last one or two digits, and the sign and
size of a round-off zero (0.0 against 7.6e-18), depend on the machine's libm, BLAS and
FMA: an exact comparison failed on a fresh machine with no change to the model."""
from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

REL = 1e-12


def _numbers(text: str):
    try:
        return np.array([float(t) for t in text.split()])
    except ValueError:
        return None


def differences(committed: str, generated: str, rel: float = REL) -> list[str]:
    """What differs beyond round-off between two MJCF texts (empty: the same model)."""
    out = []
    if committed.splitlines()[:1] != generated.splitlines()[:1]:
        out.append("the header line differs")
    a, b = list(ET.fromstring(committed).iter()), list(ET.fromstring(generated).iter())
    if [e.tag for e in a] != [e.tag for e in b]:
        return out + ["the elements differ"]
    for ea, eb in zip(a, b):
        where = f"<{ea.tag} name={ea.get('name')!r}>"
        if ea.keys() != eb.keys():
            out.append(f"{where}: attributes {ea.keys()} != {eb.keys()}")
            continue
        for k in ea.keys():
            x, y = ea.get(k), eb.get(k)
            nx, ny = _numbers(x), _numbers(y)
            if nx is None or ny is None or nx.shape != ny.shape:
                if x != y:
                    out.append(f"{where} {k}: {x!r} != {y!r}")
            elif np.any(np.abs(nx - ny) > rel * max(np.abs(nx).max(initial=0.0), np.abs(ny).max(initial=0.0))):
                out.append(f"{where} {k}: {x} != {y}")
    return out
