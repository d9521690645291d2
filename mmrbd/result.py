"""The :class:`SimulationResult`: time histories of a run, saved to and loaded from ``.npz``."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._checks import FloatArray
from .errors import MmrbdError

__all__ = ["SimulationResult"]

_ARRAYS = ("t", "q", "nu", "tau", "y", "y_ref")
_NAMES = ("velocity_names", "reduced_names", "input_names", "y_names")


@dataclass
class SimulationResult:
    """Arrays of a simulation, one row per recorded sample.

    Attributes:
        t: (N,) time [s].
        q: (N, nq) configuration.
        nu: (N, m) reduced velocity.
        tau: (N, n_inputs) the input held from t[k] to the next control update (the last row
            repeats the last applied input).
        y, y_ref: (N, k) tracked outputs and their references (scenarios), or empty (N, 0).
        logs: what the controller's ``log()`` returned, stacked: name → (N, ...).
        meta: dt, control period, wall time, robot name, ... (JSON-serialisable).

    Logged arrays are also reachable as attributes: ``result.d_hat`` is ``result.logs["d_hat"]``.
    """

    t: FloatArray
    q: FloatArray
    nu: FloatArray
    tau: FloatArray
    velocity_names: tuple[str, ...] = ()
    reduced_names: tuple[str, ...] = ()
    input_names: tuple[str, ...] = ()
    y: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    y_ref: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    y_names: tuple[str, ...] = ()
    logs: dict[str, FloatArray] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    def __getattr__(self, name: str) -> Any:
        logs = self.__dict__.get("logs", {})
        if name in logs:
            return logs[name]
        raise AttributeError(
            f"SimulationResult has no attribute {name!r}; logged arrays: {sorted(logs)}"
        )

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def error(self) -> FloatArray:
        """y − y_ref, (N, k)."""
        return np.asarray(self.y - self.y_ref)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write everything to one compressed ``.npz`` file; returns its path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays: dict[str, Any] = {k: np.asarray(getattr(self, k)) for k in _ARRAYS}
        for k, v in self.logs.items():
            arrays[f"log__{k}"] = np.asarray(v)
        arrays["__json__"] = np.array(json.dumps(
            {"meta": self.meta, **{k: list(getattr(self, k)) for k in _NAMES}}, default=str
        ))
        np.savez_compressed(path, **arrays)
        return path if path.suffix == ".npz" else path.with_suffix(path.suffix + ".npz")

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SimulationResult:
        """Read a file written by :meth:`save`."""
        path = Path(path)
        if not path.is_file():
            raise MmrbdError(f"{path}: no such result file")
        with np.load(path, allow_pickle=False) as z:
            info = json.loads(str(z["__json__"]))
            kw: dict[str, Any] = {k: z[k] for k in _ARRAYS}
            logs = {k[len("log__"):]: z[k] for k in z.files if k.startswith("log__")}
        kw.update({k: tuple(info[k]) for k in _NAMES})
        return cls(**kw, logs=logs, meta=info["meta"])
