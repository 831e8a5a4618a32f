"""
`ros2 run aux_predictor predictor`: the predictor as a node (thin shell over aux_predictor.predictor).

Subscribes to `gps/fix`, `vehicle/state` and the latched `route/profile`; publishes
`predictor/prediction` every `publish_period_s` of sim time on the controller's grid
(`horizon_s`, `grid_step_s`) and `/diagnostics` (matching confidence, age of the last fix).
In `oracle` mode the true future is read from the road bag given in `road_bag` (the paper's
exact-knowledge assumption). Inputs are processed in stamp order: a prediction stamped t uses the
fixes stamped before t, whatever order DDS delivered them in, so lockstep runs are repeatable.
"""
from __future__ import annotations

import sys

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import NavSatFix

from aux_common.messages import fill_prediction
from aux_common.node_util import (declare_fault_parameters, declare_parameters, diagnostic_array, lossy,
                                  on_parameter_change, ParamSpec, QOS_LATCHED, QOS_PREDICTION, QOS_STATUS, QOS_STREAM,
                                  time_to_ns)
from aux_msgs.msg import Prediction, RouteProfile, VehicleState


# Unit, meaning and range of every predictor setting (aux_predictor.predictor.PredictorConfig and
# MatcherConfig, flat names as config_from_parameters takes them; the defaults come from there and are
# listed in config/predictor.yaml). All are built into the predictor at start: read-only.
SETTINGS_INFO = {
    'mode': ('', 'map: GPS fixes matched on the digital map; oracle: the recorded future of road_bag',
             ('map', 'oracle')),
    'sim_dt_s': ('s', "step of the forecast's vehicle simulation", (0.01, 60.0)),
    'default_ambient_temp_degc': ('degC', 'ambient temperature until a vehicle state reports one', (-60.0, 60.0)),
    'max_fix_age_s': ('s', 'status WARN when the last accepted fix is older', (0.01, 86400.0)),
    'min_confidence': ('-', 'status WARN below this matching confidence', (0.0, 1.0)),
    'max_state_age_s': ('s', 'a vehicle speed older than this is not the start speed of the forecast',
                        (0.01, 3600.0)),
    'matcher.gps_sigma_m': ('m', 'per-axis std of a fix when the receiver gives no covariance', (0.01, 1000.0)),
    'matcher.speed_sigma_mps': ('m/s', 'white-noise std of the vehicle-speed measurement', (1e-4, 10.0)),
    'matcher.speed_bias_sigma_mps': ('m/s', 'initial std of the speed bias', (1e-4, 10.0)),
    'matcher.speed_bias_drift_mps': ('m/s/sqrt(s)', 'random-walk intensity of the speed bias', (1e-6, 1.0)),
    'matcher.standstill_mps': ('m/s', 'a speed reading below this means standing still', (1e-4, 5.0)),
    'matcher.accel_sigma_mps2': ('m/s^2', 'process noise: white acceleration', (1e-4, 10.0)),
    'matcher.gate_chi2': ('-', 'innovation gate (chi-square) on the along-route innovation', (0.01, 1000.0)),
    'matcher.max_cross_track_m': ('m', 'a fix further than this from the road is not on the route', (0.1, 10000.0)),
    'matcher.window_m': ('m', 'minimum half-width of the search window around the prediction', (1.0, 100000.0)),
    'matcher.window_sigmas': ('-', 'window half-width in units of the along-route sigma when that is larger',
                              (0.1, 100.0)),
    'matcher.lock_fixes': ('', 'consecutive accepted fixes to declare lock', (1, 10000)),
    'matcher.lost_after_rejections': ('', 'consecutive rejected fixes after which the estimate is lost', (1, 10000)),
    'matcher.reinit_after_rejections': ('', 'the same while still acquiring', (1, 10000)),
    'matcher.lost_sigma_m': ('m', 'along-route sigma beyond which the estimate counts as lost', (1.0, 1e6)),
    'matcher.confidence_sigma_m': ('m', 'along-route sigma at which the confidence has halved', (0.01, 1e5)),
    'matcher.max_stamp_lag_s': ('s', 'a measurement this much older than the filter time is rejected', (0.0, 3600.0)),
    'matcher.max_speed_age_s': ('s', 'a speed reading older than this is not used to start or prune', (0.01, 3600.0)),
    'matcher.initial_speed_sigma_mps': ('m/s', 'speed std at initialisation without a speed measurement',
                                        (0.01, 100.0)),
    'matcher.max_speed_mps': ('m/s', 'no truck goes faster (bounds the advance of a hypothesis)', (0.1, 100.0)),
    'matcher.max_ambiguous_fixes': ('', 'fixes after which unresolved branch hypotheses are dropped', (1, 100000)),
    'traffic.enabled': ('', 'scale the map forecast by the traffic factor (recent speed against the map)', ()),
    'traffic.window_s': ('s', 'the recent stretch the traffic factor measures the speed over', (1.0, 3600.0)),
    'traffic.decay_tau_s': ('s', "time constant of the traffic factor's decay toward 1 over the horizon",
                            (1.0, 86400.0)),
    'traffic.min_factor': ('-', 'floor of the traffic factor (a standing truck is forecast to creep)', (0.01, 1.0)),
    'traffic.max_factor': ('-', 'ceiling of the traffic factor', (1.0, 3.0)),
    'traffic.deadband': ('-', 'a traffic factor this close to 1 counts as 1', (0.0, 0.5)),
    'traffic.min_reference_speed_mps': ('m/s', "no traffic factor where the map's driver is slower than this",
                                        (0.1, 30.0)),
    'traffic.grid_m': ('m', 'spacing of the map points the scaled limits are written on', (1.0, 10000.0)),
    'trust.enabled': ('', 'set the trusted horizon from the recent forecast error (else: all trusted)', ()),
    'trust.window_s': ('s', 'the forecast compared with the position is about this old', (1.0, 3600.0)),
    'trust.error_m': ('m', 'forecast position error at which the forecast stops being trusted', (1.0, 1e6)),
    'estimate_mass': ('', 'estimate the gross mass from speed and drive power; forecast with it once trusted', ()),
    'mass.forgetting': ('-', "forgetting factor of the mass estimate's least squares, per used window",
                        (0.5, 1.0)),
    'mass.window_s': ('s', 'consecutive informative vehicle states per sample of the mass estimate', (0.1, 3600.0)),
    'mass.min_speed_mps': ('m/s', 'slower vehicle states are no mass samples', (0.1, 50.0)),
    'mass.min_drive_power_w': ('W', 'less drive power is no mass sample (no brake hidden in it)', (1.0, 1e6)),
    'mass.max_retarder_power_w': ('W', 'more retarder power is no mass sample', (1e-3, 1e6)),
    'mass.min_excitation_mps2': ('m/s^2', 'a window needs |dv / T + g mean sin(grade angle)| of this', (1e-4, 5.0)),
    'mass.min_mass_kg': ('kg', 'floor of the mass estimate', (1.0, 1e6)),
    'mass.max_mass_kg': ('kg', 'ceiling of the mass estimate', (1.0, 1e6)),
    'mass.max_step_s': ('s', 'a longer gap between vehicle states ends the window', (1e-3, 3600.0)),
    'mass.trust_samples': ('', 'used windows before the mass estimate is trusted', (1, 1000000)),
    'mass.trust_relative_std': ('-', 'the estimate is trusted once its std is below this share of it', (1e-6, 1.0)),
    'mass.initial_p': ('s^4/m^2', 'start value of the least squares gain (inverse prior weight)', (1e-6, 1e12)),
}

NODE_PARAMETERS = (
    ParamSpec('road_bag', '', 'oracle mode: road bag whose recorded future is published', read_only=True),
    ParamSpec('route', '', 'route name or file used as the map until route/profile arrives (empty: wait for it)',
              read_only=True),
    ParamSpec('horizon_s', 600.0, 'prediction horizon', 's', (1.0, 7200.0), read_only=True),
    ParamSpec('grid_step_s', 1.0, 'step of the time grid', 's', (0.1, 60.0), read_only=True),
    ParamSpec('publish_period_s', 10.0, 'sim time between predictions', 's', (0.1, 3600.0)),
    ParamSpec('progress_period_s', 0.0, 'sim time between predictor/progress messages (0: after every vehicle state)',
              's', (0.0, 3600.0)),
)


def settings_parameters() -> tuple:
    """A ParamSpec per predictor setting, defaults from PredictorConfig (read-only: built in at start)."""
    from aux_predictor.predictor import parameter_defaults
    specs = []
    for name, default in parameter_defaults().items():
        unit, text, allowed = SETTINGS_INFO[name]
        choices = allowed if allowed and isinstance(allowed[0], str) else ()
        specs.append(ParamSpec(name, float(default) if isinstance(default, float) else default, text, unit,
                               None if choices or not allowed else allowed, choices, read_only=True))
    return tuple(specs)


class PredictorNode(Node):

    def __init__(self, **kwargs):
        super().__init__('predictor', **kwargs)
        from aux_predictor.predictor import config_from_parameters, parameter_defaults, Predictor
        declare_parameters(self, settings_parameters() + NODE_PARAMETERS)
        on_parameter_change(self, NODE_PARAMETERS)   # publish_period_s is read at every vehicle state
        mode = self.get_parameter('mode').value
        try:
            self.predictor = Predictor(config_from_parameters(
                {name: self.get_parameter(name).value for name in parameter_defaults()}))
        except ValueError as exc:
            self.get_logger().fatal(str(exc))
            raise SystemExit(2)
        horizon, step = self.get_parameter('horizon_s').value, self.get_parameter('grid_step_s').value
        if step > horizon:
            self.get_logger().fatal(f'grid_step_s {step} exceeds horizon_s {horizon}')
            raise SystemExit(2)
        self.grid = np.arange(0.0, horizon - 1e-9, step)
        if mode == 'oracle':
            self._load_oracle(self.get_parameter('road_bag').value)
        route = self.get_parameter('route').value
        if route:
            from aux_truck.routes import load_route
            try:
                self.predictor.set_route(load_route(route))
            except ValueError as exc:
                self.get_logger().fatal(f'route {route!r}: {exc}')
                raise SystemExit(2)
        from aux_predictor.node_loop import PredictorLoop
        self.loop = PredictorLoop(self.predictor, self.grid)   # which fixes a state takes in, what is due
        self.pub = self.create_publisher(Prediction, 'predictor/prediction', QOS_PREDICTION)
        from std_msgs.msg import Header
        self.progress_pub = self.create_publisher(Header, 'predictor/progress', QOS_STREAM)  # lockstep pacing
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', QOS_STATUS)
        self.create_subscription(RouteProfile, 'route/profile', self.on_route, QOS_LATCHED)
        declare_fault_parameters(self)
        self.create_subscription(NavSatFix, 'gps/fix', lossy(self, 'gps/fix', self.on_fix), QOS_STREAM)
        self.create_subscription(VehicleState, 'vehicle/state', lossy(self, 'vehicle/state', self.on_vehicle),
                                 QOS_STREAM)
        self.get_logger().info(f'predictor ready: mode {mode}, horizon {horizon} s on a {step} s grid')

    def _load_oracle(self, road_bag):
        from aux_common.bagio import BagError
        from aux_common.road_bag import read_road_bag
        if not road_bag:
            self.get_logger().fatal('oracle mode needs the road_bag parameter')
            raise SystemExit(2)
        try:
            trace = read_road_bag(road_bag, require_route=True, with_fixes=False).trace
        except BagError as exc:
            self.get_logger().fatal(str(exc))
            raise SystemExit(2)
        if not self.predictor.set_oracle_trace(trace):
            self.get_logger().fatal(self.predictor.last_error)
            raise SystemExit(2)

    def on_route(self, msg: RouteProfile):
        ok = self.predictor.set_route_profile(msg.name, msg.distance_m, msg.altitude_m, msg.grade, msg.speed_limit_mps,
                                              msg.stop_duration_s, msg.latitude_deg, msg.longitude_deg)
        if not ok:
            self._problem(self.predictor.last_error)
        else:
            self.get_logger().info(f'route map {msg.name!r}: {len(msg.distance_m)} points')

    def on_fix(self, msg: NavSatFix):
        self.loop.add_fix(time_to_ns(msg.header.stamp), msg)

    def _problem(self, text):
        self.get_logger().error(text, throttle_duration_sec=5.0)
        self.diag_pub.publish(diagnostic_array(self, 'aux_predictor: predictor', 2, text))

    def on_vehicle(self, msg: VehicleState):
        step = self.loop.on_vehicle(time_to_ns(msg.header.stamp), msg, self.get_parameter('publish_period_s').value,
                                    self.get_parameter('progress_period_s').value)
        for t_fix, result in step.fixes:
            if not result.accepted and 'no route' not in result.reason:
                self.get_logger().warning(f'GPS fix at {t_fix / 1e9:.1f} s rejected: {result.reason}',
                                          throttle_duration_sec=10.0)
        if step.refused:
            self._problem(step.refused)
            return
        if step.forecast_error:
            self._problem(step.forecast_error)
        elif step.forecast is not None:
            self.pub.publish(fill_prediction(Prediction(header=msg.header), step.forecast))
        if step.progress:   # lockstep pacing (run_graph: every 10 s; doc/architecture.md, "Where the cores go")
            self.progress_pub.publish(msg.header)
        if step.status is not None:
            st = step.status
            self.diag_pub.publish(diagnostic_array(self, 'aux_predictor: predictor', st.level, st.message,
                                                   dict(st.key_values())))


def main(argv=None):
    from aux_common.node_util import node_main
    return node_main(PredictorNode, 'ros2 run aux_predictor predictor', __doc__, argv,
                     settings_parameters() + NODE_PARAMETERS)


if __name__ == '__main__':
    sys.exit(main())
