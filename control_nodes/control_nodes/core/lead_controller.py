"""An example force controller (README "How to extend": a new controller is this file and one
entry in core/build.py FORCE_CONTROLLERS). Not used by any shipped scenario.

P with a lead on the spool: u = Kp (e + tau de/dt), e = F_r - F_p, tau the spool's time constant
(5-22), de/dt a backward difference over the loop's dt (unfiltered, on the error: a setpoint step
kicks it). Saturates at +-1 like the thesis's P loop (5-3, 5-4). In the small-signal range the
zero at -1/tau cancels the spool's first-order lag 1/(1 + tau s). With the thesis's Kp in Lee's
loop on the hydraulic cylinders it is not in that range: its command sits at +-1 on most steps
(~95 % in a 60 s in-process run, P's ~98 %), so there it acts as a relay that switches ahead of
the error, and the spool smooths the chatter (free in the model: valves.rate_limit_per_s = 0)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class LeadForceController:
    kp_per_n: float
    time_constant_s: float
    dt_s: float
    _last_error_n: float | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.dt_s <= 0 or self.time_constant_s < 0:
            raise ValueError(f"dt_s = {self.dt_s} must be > 0, time_constant_s = {self.time_constant_s} >= 0")

    def command(self, tension_setpoint_n: float, tension_measured_n: float) -> float:
        e = tension_setpoint_n - tension_measured_n
        de = 0.0 if self._last_error_n is None else (e - self._last_error_n) / self.dt_s
        self._last_error_n = e
        return max(-1.0, min(1.0, self.kp_per_n * (e + self.time_constant_s * de)))
