"""
`ros2 run aux_controller controller`: the auxiliary controller as a node.
A thin shell over aux_controller: the receding-horizon optimal controller, rule_based, traditional.

Subscribes to `plant/state` and `predictor/prediction`; on every plant state publishes the
auxiliary command from the current plan on `controller/command` (the plant's rate), and
`controller/status` whenever a solve was made or the fallback state changed, plus `/diagnostics`.
The optimal controller solves every control horizon; a failed or late solve, a missing or stale
prediction, or a state outside the model's range switches to the rule-based fallback at once and
says why. With `lockstep:=true` (graph runs driven by the player's lockstep), a due solve waits up to
`lockstep_wait_s` of wall time for the prediction stamped at the same instant, so runs repeat.
"""
from __future__ import annotations

import collections
import dataclasses
import math
import sys

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node

from aux_common.messages import MessageError, prediction as prediction_from_message
from aux_common.node_util import (check_parameter_names, declare_fault_parameters, declare_parameters,
                                  diagnostic_array, LOCKSTEP_WENT_ON, LockstepGate, lossy, on_parameter_change,
                                  ParameterError, ParamSpec, QOS_PREDICTION, QOS_STATUS, QOS_STREAM, time_to_ns)
from aux_msgs.msg import AuxCommand, ControllerStatus, PlantState, Prediction


# The node's own parameters (config/controller_node.yaml); every controller setting
# (aux_controller.settings.PARAMETERS, config/controller.yaml) is a parameter too (settings_parameters).
NODE_PARAMETERS = (
    ParamSpec('controller', 'optimal', 'which controller runs', choices=('optimal', 'rule_based', 'traditional'),
              read_only=True),
    ParamSpec('settings_file', '', 'controller settings YAML whose values are the defaults of the setting '
              'parameters (empty: the package config/controller.yaml)', read_only=True),
    ParamSpec('lockstep', False, 'wait for the prediction of a due solve (graph lockstep runs)', read_only=True),
    ParamSpec('lockstep_wait_s', 5.0, 'lockstep: wall time a due solve waits for its prediction', 's', (0.0, 60.0)),
    ParamSpec('prediction_period_s', 10.0, "the predictor's publish period (lockstep: a due solve waits for the "
              'latest expected prediction)', 's', (0.1, 3600.0)),
    ParamSpec('plan_ahead_s', 10.0, 'length of the plan sent with each command, so the plant bridges lost commands '
              '(0: no plan)', 's', (0.0, 600.0)),
    ParamSpec('solve_ahead_switch_interval_s', 0.0005, "with solve_ahead_s > 0: the interpreter's thread switch "
              'interval (sys.setswitchinterval; Python: 0.005), the longest a callback waits for the solve thread '
              '(measured: doc/controller.md 7)', 's', (1e-6, 0.1), read_only=True),
    ParamSpec('fault_kind', 'none', 'fault injection for tests: solves fail or are late',
              choices=('none', 'fail', 'slow'), read_only=True),
    ParamSpec('fault_from_s', 0.0, 'route time the injected fault starts', 's', read_only=True),
    ParamSpec('fault_until_s', math.inf, 'route time the injected fault ends', 's', read_only=True),
)


def settings_parameters(settings) -> tuple:
    """A ParamSpec per controller setting, with the values of ``settings`` as defaults."""
    from aux_controller.settings import PARAMETER_INFO, RUNTIME_PARAMETERS
    specs = []
    for name, value in settings.parameters().items():
        unit, text, allowed = PARAMETER_INFO[name]
        choices = allowed if allowed is not None and isinstance(allowed[0], str) else ()
        specs.append(ParamSpec(name, value, text, unit, None if choices else allowed, choices,
                               read_only=name not in RUNTIME_PARAMETERS))
    return tuple(specs)


def _defaults():
    from aux_controller.factory import load_settings
    return load_settings()


class ControllerNode(Node):

    def __init__(self, **kwargs):
        super().__init__('controller', **kwargs)
        from aux_controller.factory import load_settings
        from aux_controller.model import ControlModelParamsError
        from aux_controller.settings import ControllerSettings, SettingsError
        declare_parameters(self, NODE_PARAMETERS)
        gp = lambda name: self.get_parameter(name).value  # noqa: E731
        self.kind = gp('controller')
        try:
            defaults = load_settings(gp('settings_file') or None)
        except SettingsError as exc:
            raise ParameterError(f'controller: parameter settings_file: {exc}') from None
        self.setting_specs = settings_parameters(defaults)
        declare_parameters(self, self.setting_specs)
        requested = {s.name: gp(s.name) for s in self.setting_specs}
        try:
            settings = ControllerSettings.from_mapping(requested, source='controller parameters')
        except SettingsError as exc:
            raise ParameterError(str(exc)) from None
        # parameters the settings run with another value (solver pmp: the uniform grid), logged at start
        self.settings_not_as_set = settings.not_as_set(requested) if self.kind == 'optimal' else []
        declare_fault_parameters(self)
        check_parameter_names(self)   # before the solver is built (seconds)
        try:
            self.ctrl = self._build(settings)
        except (ControlModelParamsError, ValueError) as exc:
            raise SystemExit(self._fatal(str(exc)))
        from aux_controller.factory import apply_electrical, fitted_model
        self.settings = apply_electrical(settings, fitted_model())[0]   # as the factory built the controller
        self.plan_steps = int(round(gp('plan_ahead_s') / self.settings.problem.step_s))
        self.t0_ns = None
        # the latest predictions, converted (a predictor running ahead of the plant in lockstep may
        # deliver the next one before this step's state is handled: each step takes the newest one
        # stamped at or before its own time)
        self.predictions = collections.deque(maxlen=8)
        self.prediction_ns = None         # stamp of the newest prediction received [ns]
        self.first_prediction_ns = None   # anchor of the predictor's publish grid
        self.last_fallback = None
        self.last_diag_ns = None
        self.rejected = 0
        self.cmd_pub = self.create_publisher(AuxCommand, 'controller/command', QOS_STREAM)
        self.status_pub = self.create_publisher(ControllerStatus, 'controller/status', QOS_STATUS)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', QOS_STATUS)
        self.create_subscription(PlantState, 'plant/state', lossy(self, 'plant/state', self.on_state), QOS_STREAM)
        self.create_subscription(Prediction, 'predictor/prediction',
                                 lossy(self, 'predictor/prediction', self.on_prediction), QOS_PREDICTION)
        # No subscription to plant/external_variables: the controllers take the ambient temperature from
        # the prediction (the plan's x1 is coolant minus the prediction's ambient), and the plant state's
        # callback is the lockstep's critical path, which a second message per step would share.
        self.ambient_degc = 20.0   # PlantSnapshot's ambient until the first prediction
        # (state msg, stamp) of a due solve waiting for its prediction (lockstep)
        self.gate = LockstepGate(self, self._process)
        self._switch_interval()
        on_parameter_change(self, NODE_PARAMETERS + self.setting_specs, self._check_change, self._apply_change)
        for line in self.settings_not_as_set:
            self.get_logger().warning(f'parameter {line}')
        self.get_logger().info(f'controller ready: {self.kind}'
                               + (f', solver {self.settings.solver.method}, grid {self.settings.problem.grid}, '
                                  f'terminal_soc_value {self.settings.problem.terminal_soc_value}, '
                                  f'tp {self.settings.problem.horizon_s} s, '
                                  f'tc {self.settings.supervision.control_horizon_s} s'
                                  if self.kind == 'optimal' else ''))

    def _check_change(self, changes: dict) -> str:
        """Why a runtime change is refused ('' to accept): the settings must stay consistent."""
        from aux_controller.settings import SettingsError
        setting_changes = {k: v for k, v in changes.items() if k in {s.name for s in self.setting_specs}}
        if not setting_changes:
            return ''
        try:
            self.settings.replace(**setting_changes)
        except SettingsError as exc:
            return str(exc)
        return ''

    def _apply_change(self, changes: dict) -> None:
        """Make an accepted change take effect: supervision settings from the next step, the plan length."""
        if 'plan_ahead_s' in changes:
            self.plan_steps = int(round(changes['plan_ahead_s'] / self.settings.problem.step_s))
        if any(k in {s.name for s in self.setting_specs} for k in changes):
            self.settings = self.settings.replace(**{k: v for k, v in changes.items()
                                                     if k in {s.name for s in self.setting_specs}})
            self.ctrl.change_supervision(self.settings)
            self._switch_interval()
            self.get_logger().info('settings changed: ' + ', '.join(f'{k}={v}' for k, v in changes.items()))

    def _switch_interval(self):
        """Solving ahead: a short thread switch interval, so the solve thread's Python holds up no callback long."""
        if self.kind == 'optimal' and self.settings.supervision.solve_ahead_s > 0:
            sys.setswitchinterval(self.get_parameter('solve_ahead_switch_interval_s').value)

    def close(self):
        """A solve started ahead is waited for and its worker thread ended (node_util.run, at shutdown)."""
        ctrl = getattr(self, 'ctrl', None)
        closer = getattr(ctrl, 'close', None)
        if closer is not None:
            closer()
        if getattr(ctrl, 'ahead_taken', 0) or getattr(ctrl, 'ahead_discarded', 0):
            self.get_logger().info(f'solves started ahead: {ctrl.ahead_taken} taken, {ctrl.ahead_discarded} discarded, '
                                   f'{ctrl.ahead_wait_s:.2f} s waited for them at their time, '
                                   f'{ctrl.ahead_solve_s:.2f} s of solving')

    def _fatal(self, text):
        self.get_logger().fatal(text)
        return 2

    def _build(self, settings):
        from aux_controller.factory import build_controller, fitted_model
        from aux_controller.receding_horizon import FaultInjection
        fault = None
        if self.kind == 'optimal':
            fault = FaultInjection(self.get_parameter('fault_kind').value,
                                   float(self.get_parameter('fault_from_s').value),
                                   float(self.get_parameter('fault_until_s').value))
        return build_controller(self.kind, settings, fitted_model(), fault=fault)

    # -- inputs ---------------------------------------------------------------------------------
    def reject(self, what, why):
        self.rejected += 1
        text = f'{what} rejected: {why}'
        self.get_logger().error(text, throttle_duration_sec=2.0)
        self.diag_pub.publish(diagnostic_array(self, 'aux_controller: controller', 2, text,
                                               {'rejected_inputs': self.rejected}))

    def rel_s(self, stamp_ns):
        return (stamp_ns - self.t0_ns) / 1e9

    def on_prediction(self, msg: Prediction):
        stamp = time_to_ns(msg.header.stamp)
        t0_ns = stamp if self.t0_ns is None else self.t0_ns
        try:
            problem = self.settings.problem
            prediction = prediction_from_message(msg, (stamp - t0_ns) / 1e9, problem.step_s, problem.n_steps)
        except MessageError as exc:
            return self.reject('prediction', str(exc))
        self.t0_ns = t0_ns
        self.predictions.append(prediction)
        self.ambient_degc = prediction.data.ambient_degc
        self.prediction_ns = stamp
        if self.first_prediction_ns is None:
            self.first_prediction_ns = stamp
        if self.gate.held is not None and stamp >= self.expected_prediction_ns(self.gate.held[1]):
            self.gate.release()

    def on_state(self, msg: PlantState):
        stamp = time_to_ns(msg.header.stamp)
        if not (math.isfinite(msg.coolant_temp_degc) and math.isfinite(msg.soc)):
            return self.reject('plant state', 'coolant_temp_degc or soc is not finite')
        self.gate.release()      # a newer state: the one waiting for its prediction goes ahead
        first_state = self.t0_ns is None
        if first_state:
            self.t0_ns = stamp
        # Lockstep: the predictor is not paced by the player, so wait (bounded) for the latest prediction
        # it publishes at or before this stamp, before solving or judging the prediction stale. The first
        # state waits even before discovery shows the predictor's publisher (it lagged the first state by a
        # second once, and that run did not repeat its twin: doc/testing.md 4); later ones only while a
        # predictor publishes, so a graph without one does not wait at every step.
        if self.awaits_prediction(stamp) and (self.count_publishers('predictor/prediction') > 0
                                              or (first_state and self.first_prediction_ns is None)):
            self.gate.hold((msg, stamp), self.get_parameter('lockstep_wait_s').value)
            return
        self._process(msg, stamp)

    def prediction_at(self, t_s):
        """The newest prediction stamped at or before t_s (within a microsecond), or None."""
        valid = [p for p in self.predictions if p.stamp_s <= t_s + 1e-6]
        return max(valid, key=lambda p: p.stamp_s) if valid else None

    def awaits_prediction(self, stamp_ns) -> bool:
        """Lockstep: the prediction the predictor publishes at or before stamp_ns has not come yet."""
        return (self.ctrl.uses_prediction and self.get_parameter('lockstep').value
                and (self.prediction_ns is None or self.prediction_ns < self.expected_prediction_ns(stamp_ns)))

    def expected_prediction_ns(self, stamp_ns):
        """Stamp of the latest prediction the predictor publishes at or before stamp_ns (its grid)."""
        if self.first_prediction_ns is None:
            return stamp_ns
        period = int(round(self.get_parameter('prediction_period_s').value * 1e9))
        return self.first_prediction_ns + ((stamp_ns - self.first_prediction_ns) // period) * period

    # -- control --------------------------------------------------------------------------------
    def _process(self, msg, stamp):
        from aux_common.interfaces import PlantSnapshot
        t = self.rel_s(stamp)
        load = msg.electrical_load_w if math.isfinite(msg.electrical_load_w) else 1200.0
        snap = PlantSnapshot(t, float(msg.coolant_temp_degc), float(msg.soc), self.ambient_degc, float(load))
        if self.awaits_prediction(stamp):
            # run_graph counts these lines: a lockstep run that has one may not repeat
            self.get_logger().warning(f'{LOCKSTEP_WENT_ON} the prediction for t={t:.0f} s')
        n_solves = len(self.ctrl.solve_times_s)
        status = self.ctrl.update(t, snap, self.prediction_at(t))
        cmd = self.ctrl.command_at(t, snap)
        out = AuxCommand(header=msg.header)
        if cmd is None:
            out.pump_speed = out.fan_speed = out.generator_power = math.nan
            out.mode = 'traditional'
        else:
            out.pump_speed, out.fan_speed, out.generator_power = float(cmd.pump_speed), float(cmd.fan_speed), \
                float(cmd.generator_power)
            out.mode = cmd.mode
            plan = self.ctrl.plan_ahead(t, self.plan_steps)
            if plan:
                out.plan_step_s = float(self.settings.problem.step_s)
                out.plan_pump_speed, out.plan_fan_speed, out.plan_generator_power = (
                    [float(u[i]) for u in plan] for i in range(3))
        self.cmd_pub.publish(out)
        solved = len(self.ctrl.solve_times_s) > n_solves
        if solved or status.fallback_active != self.last_fallback:
            if status.fallback_active and not self.last_fallback:
                self.get_logger().warning(f'fallback to rule_based at t={t:.0f} s: {status.fallback_reason}')
            elif self.last_fallback and not status.fallback_active:
                self.get_logger().info(f'optimal control again at t={t:.0f} s')
            self.last_fallback = status.fallback_active
            fields = dataclasses.asdict(status)
            st = ControllerStatus(header=msg.header, solved=solved)
            for key, value in fields.items():
                setattr(st, key, float(value) if isinstance(value, float) else value)
            self.status_pub.publish(st)
        if self.last_diag_ns is None or stamp - self.last_diag_ns >= 10_000_000_000 or solved and not status.success:
            self.last_diag_ns = stamp
            level = 1 if status.fallback_active and self.kind == 'optimal' else 0
            self.diag_pub.publish(diagnostic_array(self, 'aux_controller: controller', level,
                                                   f'fallback: {status.fallback_reason}' if level else 'ok', {
                                                       'controller': self.kind, 'solver': status.solver,
                                                       'status': status.status, 'solve_time_s': status.solve_time_s,
                                                       'rejected_inputs': self.rejected}))


def main(argv=None):
    from aux_common.node_util import node_main
    return node_main(ControllerNode, 'ros2 run aux_controller controller', __doc__, argv,
                     NODE_PARAMETERS + settings_parameters(_defaults()))


if __name__ == '__main__':
    sys.exit(main())
