"""
The predictor node's per-message logic without ROS.

Which fixes a vehicle state takes in, when a prediction, a status and a progress message are due.

``PredictorLoop`` holds the fixes waiting for their vehicle state and the publishing clock; the
node (predictor_node.py) converts messages, calls ``add_fix`` / ``on_vehicle`` and publishes what
``on_vehicle`` returns. bench/predictor_step.py replays a road bag through the same class, so the
benchmark runs exactly the node's sequence of calls. Messages are read by their field names only
(NavSatFix, VehicleState), so rosbags' and rclpy's messages both do.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from aux_common.interfaces import Forecast
from aux_predictor.map_matching import FixResult
from aux_predictor.predictor import Predictor, PredictorStatus

# [ns] sim time between two statuses on /diagnostics.
STATUS_PERIOD_NS = 5_000_000_000


@dataclasses.dataclass
class LoopStep:
    """What one vehicle state produced, for the node to log and publish."""

    fixes: list[tuple[int, FixResult]]        # (stamp [ns], result) of each fix taken in, in stamp order
    refused: str = ''                         # the vehicle state was refused (then nothing else follows)
    forecast: Forecast | None = None          # a prediction to publish
    forecast_error: str = ''                  # a prediction was due but could not be made
    status: PredictorStatus | None = None     # a status to publish
    progress: bool = False                    # the lockstep progress (predictor/progress) is due


class PredictorLoop:
    """
    The node's sequence: fixes stamped before a state, the state, a prediction when due, a status every 5 s.

    The progress once per ``progress_period_s`` (0: after every accepted state).
    """

    def __init__(self, predictor: Predictor, time_grid_s: np.ndarray):
        self.predictor = predictor
        self.grid = time_grid_s
        self.pending_fixes: list[tuple[int, object]] = []
        self.last_pub_ns: int | None = None
        self.last_diag_ns: int | None = None
        self.last_progress_ns: int | None = None

    def add_fix(self, stamp_ns: int, fix) -> None:
        """A NavSatFix (or anything with its fields) stamped stamp_ns; taken in by the next later state."""
        self.pending_fixes.append((stamp_ns, fix))

    def on_vehicle(self, stamp_ns: int, state, publish_period_s: float, progress_period_s: float = 0.0) -> LoopStep:
        """A VehicleState (or anything with its fields) stamped stamp_ns."""
        p = self.predictor
        # Fixes stamped before this state, in stamp order; later ones wait for the next state.
        self.pending_fixes.sort(key=lambda item: item[0])
        out = LoopStep([])
        while self.pending_fixes and self.pending_fixes[0][0] < stamp_ns:
            t_fix, fix = self.pending_fixes.pop(0)
            out.fixes.append((t_fix, p.update_fix(t_fix / 1e9, fix.latitude, fix.longitude, fix.status.status,
                                                  fix.position_covariance, fix.position_covariance_type)))
        if not p.update_vehicle_state(
                stamp_ns / 1e9, state.speed_mps, state.ambient_temp_degc, state.time_s,
                acceleration_mps2=state.acceleration_mps2, grade=state.grade, gear=state.gear,
                drive_power_w=state.drive_power_w, fuel_injected=state.fuel_injected,
                retarder_power_w=state.retarder_power_w):
            out.refused = p.last_error or 'vehicle state refused'
            return out
        period_ns = int(round(publish_period_s * 1e9))
        if self.last_pub_ns is None or stamp_ns - self.last_pub_ns >= period_ns:
            forecast = p.predict(stamp_ns / 1e9, self.grid)
            if forecast is None:
                out.forecast_error = p.last_error or 'no prediction'
            else:
                self.last_pub_ns = stamp_ns
                out.forecast = forecast
        if self.last_diag_ns is None or stamp_ns - self.last_diag_ns >= STATUS_PERIOD_NS:
            self.last_diag_ns = stamp_ns
            out.status = p.status(stamp_ns / 1e9)
        if self.last_progress_ns is None or stamp_ns - self.last_progress_ns >= progress_period_s * 1e9:
            self.last_progress_ns = stamp_ns
            out.progress = True
        return out
