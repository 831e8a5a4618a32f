"""
The coolant guard: the measured coolant temperature's say over a plan made on a model that can be off.

Near a limit pump and fan blend towards full or least cooling, engaged at once and released slowly,
with rate limits near the limits; a fallback takes over from the plan without a step in the radiator
flow (``hand_over``); and solver output is clipped into the input bounds. Why the guard has this
shape, and what it was measured against: doc/controller.md, section 8.
"""
from __future__ import annotations

import math

from aux_common.interfaces import Command
from aux_controller.model import ControlModelParams, psi_c
from aux_controller.settings import ControllerSettings

# [1/s] the fastest rise of the radiator flow u1 while a fallback drives after another command: a step from
# a plan's low flow flushes the cold radiator into the engine and takes the rise across it above its limit
# at full pump speed (measured on the truth plant; doc/controller.md, section 8, "Hand-over to the fallback").
FALLBACK_PUMP_SLEW_PER_S = 0.02


def guard_weights(coolant_temp_degc: float, settings: ControllerSettings,
                  coolant_next_degc: float | None = None) -> tuple[float, float]:
    """
    How far the measured coolant has gone into the guard zone at the top and at the bottom, 0..1.
    The measured value or its one-step extrapolation ``coolant_next_degc``, whichever is closer to the
    limit: nothing at 2 g from a limit (the plan's own bound with the default 1 K margin), all at g
    (g = guard_band_k).
    """
    g = settings.supervision.guard_band_k
    if g <= 0:
        return 0.0, 0.0
    t_next = coolant_temp_degc if coolant_next_degc is None else coolant_next_degc
    hot = max(coolant_temp_degc, t_next)
    cold = min(coolant_temp_degc, t_next)
    return (min(max((hot - (settings.problem.coolant_max_degc - 2 * g)) / g, 0.0), 1.0),
            min(max(((settings.problem.coolant_min_degc + 2 * g) - cold) / g, 0.0), 1.0))


def blend_command(u, w_hot: float, w_cold: float, settings: ControllerSettings) -> tuple[float, float, float]:
    """Pump and fan moved the fraction w_hot towards full cooling, or w_cold towards the least."""
    if w_hot >= w_cold:
        w, target = w_hot, (1.0, 1.0)
    else:
        w, target = w_cold, (settings.problem.pump_min, settings.problem.fan_min)
    if w <= 0.0:
        return u[0], u[1], u[2]
    return (1.0 - w) * u[0] + w * target[0], (1.0 - w) * u[1] + w * target[1], u[2]


class CoolantGuard:
    """
    The measured coolant temperature's say over the plan (the plan comes from a model that can be off).

    ``apply(t_s, coolant_temp_degc, u)`` returns the guarded (u1, u2, u3): near a limit pump and fan
    are blended towards full or least cooling (``guard_weights``, with the one-step extrapolation of
    the measured rate); the blend engages at once and is released at ``guard_release_per_s``; within
    ``guard_slew_zone_k`` of the bottom limit the rise of pump and fan is rate-limited, near the top
    their fall (``guard_slew_per_s``); what the guard adds to pump and fan power the generator adds
    too, so the buffer follows the plan. ``pass_through`` records another controller's command.
    Why, and the events on koblenz_trier that shaped it: doc/controller.md, section 8.
    """

    def __init__(self, settings: ControllerSettings, params: ControlModelParams | None = None):
        self.settings = settings
        self.params = params or ControlModelParams()
        self.reset()

    def reset(self) -> None:
        self._t_s = None
        self._temp_degc = math.nan
        self._u = None
        self._w = (0.0, 0.0)

    def observe(self, t_s: float, coolant_temp_degc: float, u12, w=(0.0, 0.0)) -> None:
        """Remember what was measured and applied (also while another controller commands)."""
        self._t_s, self._temp_degc = t_s, coolant_temp_degc
        self._u, self._w = (float(u12[0]), float(u12[1])), w

    def pass_through(self, t_s: float, coolant_temp_degc: float, cmd: Command) -> Command:
        """``cmd`` unchanged (another controller's, e.g. the fallback), remembered as applied."""
        self.observe(t_s, coolant_temp_degc, (cmd.pump_speed, cmd.fan_speed))
        return cmd

    def hand_over(self, t_s: float, coolant_temp_degc: float, cmd: Command) -> Command:
        """
        A fallback's ``cmd`` after the last applied command, its radiator flow u1 rising slowly.

        u1 rises at most FALLBACK_PUMP_SLEW_PER_S per second from the last applied one; falls, the fan and the
        generator follow ``cmd``, and the generator does not pay for pump power held back. The command as it is
        when nothing was applied in the last two steps (no command to hand over from). Remembered as applied.
        """
        s = self.settings
        dt = None if self._t_s is None else t_s - self._t_s
        if dt is None or not 0.0 < dt <= 2.0 * s.problem.step_s or self._u is None:
            return self.pass_through(t_s, coolant_temp_degc, cmd)
        u1 = min(cmd.pump_speed, max(self._u[0] + FALLBACK_PUMP_SLEW_PER_S * dt, s.problem.pump_min))
        p = self.params
        saved = (psi_c(cmd.pump_speed, cmd.fan_speed, p) - psi_c(u1, cmd.fan_speed, p)) / p.c8
        u3 = min(max(cmd.generator_power - saved, 0.0), 1.0)
        self.observe(t_s, coolant_temp_degc, (u1, cmd.fan_speed))
        return Command(u1, cmd.fan_speed, u3, cmd.mode)

    def apply(self, t_s: float, coolant_temp_degc: float, u) -> tuple[float, float, float]:
        s = self.settings
        h = s.problem.step_s
        dt = None if self._t_s is None else t_s - self._t_s
        fresh = dt is not None and 0.0 < dt <= 2.0 * h and math.isfinite(self._temp_degc)
        t_next = (coolant_temp_degc + (coolant_temp_degc - self._temp_degc) / dt * h) if fresh else None
        w_hot, w_cold = guard_weights(coolant_temp_degc, s, t_next)
        if fresh:
            w_hot = max(w_hot, self._w[0] - s.supervision.guard_release_per_s * dt)
            w_cold = max(w_cold, self._w[1] - s.supervision.guard_release_per_s * dt)
        u1, u2, u3 = blend_command(u, w_hot, w_cold, s)
        if fresh and s.supervision.guard_band_k > 0 and s.supervision.guard_slew_zone_k > 0:
            step = s.supervision.guard_slew_per_s * dt
            if coolant_temp_degc < s.problem.coolant_min_degc + s.supervision.guard_slew_zone_k:
                u1 = min(u1, max(self._u[0] + step, s.problem.pump_min))
                u2 = min(u2, max(self._u[1] + step, s.problem.fan_min))
            elif coolant_temp_degc > s.problem.coolant_max_degc - s.supervision.guard_slew_zone_k:
                u1 = max(u1, min(self._u[0] - step, 1.0))
                u2 = max(u2, min(self._u[1] - step, 1.0))
        self.observe(t_s, coolant_temp_degc, (u1, u2), (w_hot, w_cold))
        p = self.params
        extra = (psi_c(u1, u2, p) - psi_c(u[0], u[1], p)) / p.c8
        if extra > 0:
            u3 = min(u3 + extra, 1.0)
        return u1, u2, u3


def clip_command(u, settings: ControllerSettings) -> tuple[float, float, float]:
    """Solver output within its bounds up to the tolerance: clip it exactly into the input bounds."""
    return (float(min(max(u[0], settings.problem.pump_min), 1.0)), float(min(max(u[1], settings.problem.fan_min), 1.0)),
            float(min(max(u[2], 0.0), 1.0)))
