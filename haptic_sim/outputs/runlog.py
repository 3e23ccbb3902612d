"""What a run records, at the controller rate: the in-memory log and its parquet form.

Column names carry their SI unit as a suffix (``F_d_x_N``, ``tau_m_1_Nm``, ``t_s``), so
``timeseries.parquet`` is self-describing. Body poses are kept separately, at the same
samples, for the 3D animation of the recording.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from haptic_sim.outputs.files import atomic_output


@dataclass
class RunLog:
    """Preallocated sample buffers, filled row by row by the co-simulation loop: ``data``
    (n_max x columns, NaN until filled), ``body_xpos`` (n_max x n_bodies x 3) and
    ``body_xquat`` (n_max x n_bodies x 4)."""

    columns: list[str]
    n_max: int
    n_bodies: int
    body_names: list[str] = field(default_factory=list)
    n: int = 0

    def __post_init__(self):
        self.index = {c: k for k, c in enumerate(self.columns)}
        self.data = np.full((self.n_max, len(self.columns)), np.nan)
        self.body_xpos = np.zeros((self.n_max, self.n_bodies, 3))
        self.body_xquat = np.zeros((self.n_max, self.n_bodies, 4))

    def next_sample(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The next sample's row and its body positions and quaternions (views to fill in
        place); ``n += 1`` completes that sample."""
        k = self.n
        return self.data[k], self.body_xpos[k], self.body_xquat[k]

    def append(self, row: np.ndarray, xpos: np.ndarray, xquat: np.ndarray) -> None:
        data, body_xpos, body_xquat = self.next_sample()
        data[:], body_xpos[:], body_xquat[:] = row, xpos, xquat
        self.n += 1

    def column(self, name: str) -> np.ndarray:
        return self.data[: self.n, self.index[name]]

    def as_dict(self) -> dict[str, np.ndarray]:
        return {c: self.data[: self.n, k] for k, c in enumerate(self.columns)}

    def write_parquet(self, path: Path, rows_per_group: int = 8192) -> None:
        """Atomic: written to a temporary name, then renamed. Written a row group of
        ``rows_per_group`` samples at a time, so that the copies a write needs (contiguous
        columns, the encoder's buffers) are those of one group, not of the whole log. Plain
        encoding, no dictionary: a dictionary per float64 column (Arrow's default) is
        abandoned once it fills, after costing its memory and its time (float signals rarely
        repeat).
        Each column goes to Arrow as a float64 buffer (``pa.Array.from_buffers``):
        ``pa.array(ndarray)`` would import pandas only to check the array is not a pandas
        object."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        schema = pa.schema([(c, pa.float64()) for c in self.columns])
        with atomic_output(path) as tmp, pq.ParquetWriter(tmp, schema, use_dictionary=False) as writer:
            for a in range(0, max(self.n, 1), rows_per_group):
                block = self.data[a: min(self.n, a + rows_per_group)]
                arrays = [pa.Array.from_buffers(pa.float64(), len(block), [None, pa.py_buffer(np.ascontiguousarray(v))])
                          for v in block.T]
                writer.write_table(pa.Table.from_arrays(arrays, schema=schema))
