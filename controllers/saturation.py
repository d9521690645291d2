"""Actuator saturation as a controller wrapper: τ_applied = clip(τ_cmd, −τ_max, τ_max).

The plant never clips its inputs (:func:`mmrbd.simulate` only *reports* samples over the
effort limits); comparisons between controllers are only fair under the same limits, so
:class:`Saturated` applies them before the torques reach the plant, per input:

    τ_applied,i = min(max(τ_cmd,i, −τ_max,i), τ_max,i)        [N m | N]

with ``τ_max = robot.input_limits`` (the URDF ``effort``; ∞ = no limit). It counts how long
each input was clipped: over each interval between two successive calls at increasing times
(the control period in the sampled mode), the input counts as saturated when the command of
the interval's start exceeded its limit (|τ_cmd,i| > τ_max,i). ``log()`` adds the commanded
τ (``tau_commanded``) and the saturation flags (``saturated``) to the wrapped controller's log.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from mmrbd._checks import FloatArray
from mmrbd.errors import ConfigurationError

__all__ = ["Saturated", "install_law", "saturated"]


class Saturated:
    """``controller`` with its torques clipped at ``limits`` (n_inputs,) [N m | N] (> 0, ∞ ok).

    ``input_names`` (optional) names the inputs in :meth:`saturation_summary`.
    """

    def __init__(self, controller: Any, limits: Any,
                 input_names: tuple[str, ...] | None = None) -> None:
        try:
            lim = np.array(limits, dtype=float).ravel()
        except (TypeError, ValueError):
            raise ConfigurationError(f"saturation limits must be numbers [N m | N], got "
                                     f"{limits!r}") from None
        if lim.size == 0 or np.any(np.isnan(lim)) or np.any(lim <= 0):
            raise ConfigurationError(f"saturation limits must be > 0 (∞ for no limit), got "
                                     f"{lim.tolist()}")
        if input_names is not None and len(input_names) != lim.size:
            raise ConfigurationError(f"{len(input_names)} input names for {lim.size} limits")
        self.controller, self.limits = controller, lim
        self.input_names = input_names or tuple(f"u{i}" for i in range(lim.size))
        self.reset_counters()

    def reset_counters(self) -> None:
        """Zero the saturated times and the peak commanded torques."""
        self.saturated_time = np.zeros(self.limits.size)
        self.peak_commanded = np.zeros(self.limits.size)
        self._t_last: float | None = None
        self._sat_last = np.zeros(self.limits.size, dtype=bool)
        self._cmd = np.zeros(self.limits.size)

    def reset(self) -> None:
        self.reset_counters()
        fn = getattr(self.controller, "reset", None)
        if fn is not None:
            fn()

    def _clip(self, t: float, tau: FloatArray) -> FloatArray:
        if tau.shape != self.limits.shape:
            raise ConfigurationError(f"the wrapped controller returned τ of shape {tau.shape}, "
                                     f"the limits have {self.limits.shape}")
        if self._t_last is not None and t > self._t_last:
            self.saturated_time += (t - self._t_last) * self._sat_last
        if self._t_last is None or t > self._t_last:
            self._t_last = t
        self._cmd = tau
        self._sat_last = np.abs(tau) > self.limits
        np.maximum(self.peak_commanded, np.abs(tau), out=self.peak_commanded)
        return np.asarray(np.clip(tau, -self.limits, self.limits))

    def __call__(self, t: float, q: FloatArray, nu: FloatArray) -> FloatArray:
        return self._clip(t, np.asarray(self.controller(t, q, nu), dtype=float))

    # the continuous mode, when the wrapped controller has one
    def initial_state(self, t: float, q: FloatArray, nu: FloatArray) -> Any:
        if not hasattr(self.controller, "initial_state"):
            raise ConfigurationError("the wrapped controller has no continuous mode "
                                     "(initial_state/evaluate)")
        self.reset_counters()
        return self.controller.initial_state(t, q, nu)

    def evaluate(self, t: float, q: FloatArray, nu: FloatArray, xc: FloatArray
                 ) -> tuple[FloatArray, FloatArray]:
        tau, xcd = self.controller.evaluate(t, q, nu, xc)
        return self._clip(t, np.asarray(tau, dtype=float)), xcd

    def log(self) -> dict[str, Any]:
        fn = getattr(self.controller, "log", None)
        out: dict[str, Any] = dict(fn()) if fn is not None else {}
        out["tau_commanded"] = self._cmd.copy()
        out["saturated"] = self._sat_last.astype(float)
        return out

    def saturation_summary(self, t_end: float | None = None) -> dict[str, dict[str, float]]:
        """{input: {"limit", "saturated_time_s", "peak_commanded"}} [N m | N, s]; ``t_end``
        (the run's end time) closes the last interval (the last command held until then)."""
        sat = self.saturated_time.copy()
        if t_end is not None and self._t_last is not None and t_end > self._t_last:
            sat += (t_end - self._t_last) * self._sat_last
        return {n: {"limit": float(self.limits[i]),
                    "saturated_time_s": float(sat[i]),
                    "peak_commanded": float(self.peak_commanded[i])}
                for i, n in enumerate(self.input_names)}



def saturated(controller: Any, plant: Any) -> tuple[Saturated, Callable[[Any], None]]:
    """``controller`` clipped at ``plant``'s effort limits, and the ``post`` hook that writes
    the time each input spent clipped to ``result.meta["saturation"]``."""
    law = Saturated(controller, plant.input_limits, plant.input_names)

    def post(result: Any) -> None:
        result.meta["saturation"] = law.saturation_summary(float(result.t[-1]))

    return law, post


def install_law(setup: Any, law: Any, saturate: bool) -> None:
    """Make ``law`` the controller of the scenario ``setup``; with ``saturate`` wrapped by
    :func:`saturated`, its summary written after the setup's own ``post`` (if any)."""
    if saturate:
        law, post = saturated(law, setup.plant)
        before = setup.post

        def chained(result: Any) -> None:
            if before is not None:
                before(result)
            post(result)

        setup.post = chained
    setup.controller = law
