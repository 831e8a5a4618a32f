"""
`ros2 run aux_plant plant`: the cooling and electrical plant as a node (thin shell over aux_plant.plant).

Subscribes to `vehicle/state` (from a road bag being played) and `controller/command`; on every
vehicle state it integrates the plant from the previous stamp to this one with the latest command,
and publishes `plant/state`, `plant/external_variables` (as measured) and `/diagnostics`. Time is
taken from the message stamps (sim time), never the wall clock. A command older than
`command_timeout_s` makes the plant fall back to the mechanical reference behaviour (thermostat and
clutch, voltage regulator) and say so, instead of holding the last command forever.
"""
from __future__ import annotations

import math
import sys

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node

from aux_common.messages import MessageError, vehicle_sample
from aux_common.node_util import (declare_fault_parameters, declare_parameters, diagnostic_array, LOCKSTEP_WENT_ON,
                                  LockstepGate, lossy, on_parameter_change, ParameterError, ParamSpec, QOS_STATUS,
                                  QOS_STREAM, time_to_ns)
from aux_msgs.msg import AuxCommand, ExternalVariables, PlantState, VehicleState

VEHICLE_STATE_FIELD_TYPES = VehicleState.get_fields_and_field_types()

# The node's parameters (config/plant.yaml lists them with these defaults). Changeable at run time:
# command_timeout_s and command_wait_s (read at every step); the rest is built into the plant at start.
PARAMETERS = (
    ParamSpec('drive_variant', 'electric', 'electric: pump and fan commanded by the controller; mechanical: the '
              'reference truck (crankshaft pump, viscous fan clutch, nothing commanded)',
              choices=('electric', 'mechanical'), read_only=True),
    ParamSpec('plant_params_file', '', 'plant physics YAML (aux_plant.plant_params: a value and a source for every '
              'parameter); empty: the bundled config/plant_<drive_variant>.yaml of the variant', read_only=True),
    ParamSpec('params_file', '', 'deprecated alias of plant_params_file (removed in the next release)', read_only=True),
    ParamSpec('command_timeout_s', 1.5, 'sim time after which a command (bridged by its plan) is stale and the '
              'mechanical fallback takes over', 's', (0.1, 600.0)),
    ParamSpec('lockstep', False, 'graph runs in lockstep: a step waits (command_wait_s) for the command of its start',
              read_only=True),
    ParamSpec('command_wait_s', 0.5, 'lockstep: wall time a step waits for the command of its start while a '
              'controller is publishing (keeps lockstep runs repeatable whatever order DDS delivers in)', 's',
              (0.0, 10.0)),
    ParamSpec('initial_coolant_temp_degc', math.nan, "coolant temperature at the start (NaN: the parameter file's)",
              'degC', read_only=True),
    ParamSpec('initial_soc', math.nan, "buffer state of charge at the start, 0..1 (NaN: the parameter file's)", '-',
              read_only=True),
)


class PlantNode(Node):

    def __init__(self, **kwargs):
        super().__init__('plant', **kwargs)
        from aux_plant.plant import Plant, command_for_step
        from aux_common.interfaces import PlantInputError, VehicleSample, check_command
        from aux_plant import node_step
        self._command_for_step, self._node_step = command_for_step, node_step
        from aux_plant.plant_params import load_plant_params
        self._VehicleSample, self._check_command, self._InputError = VehicleSample, check_command, PlantInputError
        declare_parameters(self, PARAMETERS)
        gp = lambda name: self.get_parameter(name).value  # noqa: E731
        variant, params_file = gp('drive_variant'), gp('plant_params_file')
        if gp('params_file'):
            if params_file:
                raise ParameterError('plant: give plant_params_file only (params_file is its deprecated alias)')
            self.get_logger().warning('parameter params_file is deprecated and goes in the next release: '
                                      'use plant_params_file')
            params_file = gp('params_file')
        t0, soc0 = gp('initial_coolant_temp_degc'), gp('initial_soc')
        if not (math.isnan(t0) or -40.0 <= t0 <= 130.0):
            raise ParameterError(f'plant: parameter initial_coolant_temp_degc:={t0} refused: must be NaN or a '
                                 'floating-point number in [-40.0, 130.0] degC')
        if not (math.isnan(soc0) or 0.0 <= soc0 <= 1.0):
            raise ParameterError(f'plant: parameter initial_soc:={soc0} refused: must be NaN or a floating-point '
                                 'number in [0.0, 1.0]')
        try:
            params = load_plant_params(params_file or variant)
        except ValueError as exc:
            raise SystemExit(self._fatal(str(exc)))
        if params.variant != variant:
            raise SystemExit(self._fatal(f'{params_file}: variant {params.variant!r} differs from '
                                         f'drive_variant {variant!r}'))
        self.plant = Plant(params)
        self._initial = (self.get_parameter('initial_coolant_temp_degc').value, self.get_parameter('initial_soc').value)
        self.variant = variant
        self.lockstep = gp('lockstep')          # read-only
        self.last_stamp_ns = None
        self.command = None            # (u1, u2, u3) or None
        self.command_stamp_ns = None
        self.command_mode = ''
        self.command_plan = None       # (step_s, [(u1, u2, u3), ...]) sent with the command, or None
        self.bridged_steps = 0         # steps run on a plan because the newer command did not arrive
        self.rejected = 0
        self.last_error = ''
        self.state_pub = self.create_publisher(PlantState, 'plant/state', QOS_STREAM)
        self.ext_pub = self.create_publisher(ExternalVariables, 'plant/external_variables', QOS_STREAM)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', QOS_STATUS)
        declare_fault_parameters(self)
        self.create_subscription(VehicleState, 'vehicle/state', lossy(self, 'vehicle/state', self.on_vehicle),
                                 QOS_STREAM)
        self.create_subscription(AuxCommand, 'controller/command', lossy(self, 'controller/command', self.on_command),
                                 QOS_STREAM)
        self._last_diag_ns = None
        self._last_fallback = None
        # (sample, header, stamp) waiting for the command of its step (lockstep)
        self.gate = LockstepGate(self, self._step)
        # command_timeout_s and command_wait_s are read at every step: rclpy's range check is all they need
        on_parameter_change(self, PARAMETERS)
        self.get_logger().info(f'plant ready: {variant} drive, command timeout '
                               f'{self.get_parameter("command_timeout_s").value} s')

    def _fatal(self, text):
        self.get_logger().fatal(text)
        return 2

    def reject(self, what, why):
        self.rejected += 1
        self.last_error = f'{what} rejected: {why}'
        self.get_logger().error(self.last_error, throttle_duration_sec=2.0)
        self.diag_pub.publish(diagnostic_array(self, 'aux_plant: plant', 2, self.last_error,
                                               {'rejected_inputs': self.rejected}))

    def on_command(self, msg: AuxCommand):
        stamp = time_to_ns(msg.header.stamp)
        if msg.mode == 'traditional':
            self.command, self.command_stamp_ns, self.command_mode = None, stamp, msg.mode
            self.command_plan = None
            if self.gate.held is not None and stamp >= self.last_stamp_ns:
                self.gate.release()
            return
        try:
            command = self._check_command((msg.pump_speed, msg.fan_speed, msg.generator_power))
        except self._InputError as exc:
            self.reject('command', str(exc))
            return
        if self.last_stamp_ns is not None and stamp > self.last_stamp_ns + 5_000_000_000:
            self.reject('command', f'stamp {stamp / 1e9:.3f} s lies in the future of the plant '
                                   f'({self.last_stamp_ns / 1e9:.3f} s)')
            return
        plan = self._check_plan(msg)
        if plan is False:
            return
        self.command, self.command_stamp_ns, self.command_mode = command, stamp, msg.mode
        self.command_plan = plan
        if self.gate.held is not None and stamp >= self.last_stamp_ns:
            self.gate.release()

    def _check_plan(self, msg):
        """The command's plan ahead as (step_s, [(u1, u2, u3), ...]), None without one, False if rejected."""
        try:
            return self._node_step.command_plan(msg)
        except self._InputError as exc:
            self.reject('command', str(exc))
            return False

    def current_command(self, now_ns):
        """
        The command to hold over the coming step, or (None, reason) for the fallback.
        The latest command, or where it is older than a step and came with a plan, the plan's value for
        now (a lost command is bridged by what the controller meant), up to command_timeout_s.
        """
        if self.command_stamp_ns is None:
            return None, 'no command received yet'
        command, reason, bridged = self._command_for_step((now_ns - self.command_stamp_ns) / 1e9,
                                                          self.get_parameter('command_timeout_s').value,
                                                          self.command, self.command_plan)
        self.bridged_steps += bridged
        return command, reason

    def on_vehicle(self, msg: VehicleState):
        stamp = time_to_ns(msg.header.stamp)
        try:
            sample = vehicle_sample(msg, VEHICLE_STATE_FIELD_TYPES)
        except MessageError as exc:
            self.reject('vehicle state', str(exc))
            return
        self.gate.release()      # a newer sample: the held step goes ahead with what it has
        if self.last_stamp_ns is None:
            t0, soc0 = self._initial
            self.plant.reset(coolant_temp_degc=None if math.isnan(t0) else t0, soc=None if math.isnan(soc0) else soc0,
                             ambient_temp_degc=sample.ambient_temp_degc)
            self.last_stamp_ns, self.last_sample = stamp, sample
            self.publish_initial(sample, msg.header)
            return
        if stamp <= self.last_stamp_ns:
            self.reject('vehicle state',
                        f'stamp {stamp / 1e9:.3f} s not after the previous {self.last_stamp_ns / 1e9:.3f} s')
            return
        if (self.variant == 'electric' and self.lockstep
                and (self.command_stamp_ns is None or self.command_stamp_ns < self.last_stamp_ns)
                and self.count_publishers('controller/command') > 0):
            # The command for this step's start is on its way (or queued behind this message): wait for it.
            self.gate.hold((sample, msg.header, stamp), self.get_parameter('command_wait_s').value)
            return
        self._step(sample, msg.header, stamp)

    def _step(self, sample, header, stamp):
        dt_s = (stamp - self.last_stamp_ns) / 1e9
        if self.variant == 'mechanical':
            command, reason = None, ''
        else:
            if self.lockstep and (self.command_stamp_ns is None or self.command_stamp_ns < self.last_stamp_ns):
                # run_graph counts these lines: a lockstep run that has one may not repeat
                self.get_logger().warning(f'{LOCKSTEP_WENT_ON} the command stamped {self.last_stamp_ns / 1e9:.1f} s')
            command, reason = self.current_command(self.last_stamp_ns)
        # The previous sample holds over the step (a road profile's row holds until the next), as in
        # the in-process closed loop; the command is the one valid at the step's start.
        out, state, external = self._node_step.step_messages(self.plant, dt_s, self.last_sample, sample, command,
                                                             reason, header)
        self.last_stamp_ns, self.last_sample = stamp, sample
        self.publish(out, state, external, stamp)

    def publish_initial(self, sample, header):
        """The state at the first sample, before any step: temperatures and SOC; flows and powers NaN."""
        state, external = self._node_step.initial_messages(self.plant, sample, header)
        self.state_pub.publish(state)
        self.ext_pub.publish(external)

    def publish(self, out, state, external, stamp):
        self.state_pub.publish(state)
        self.ext_pub.publish(external)
        changed = out.fallback_active != self._last_fallback
        if changed or self._last_diag_ns is None or stamp - self._last_diag_ns >= 10_000_000_000:
            self._last_diag_ns, self._last_fallback = stamp, out.fallback_active
            level, text = (1, f'fallback: {out.fallback_reason}') if out.fallback_active else (0, 'ok')
            if changed and out.fallback_active:
                self.get_logger().warning(f'mechanical fallback at t={stamp / 1e9:.1f} s: {out.fallback_reason}')
            self.diag_pub.publish(diagnostic_array(self, 'aux_plant: plant', level, text, {
                'coolant_temp_degc': f'{out.coolant_temp_degc:.2f}', 'soc': f'{out.soc:.3f}',
                'fallback_active': out.fallback_active, 'rejected_inputs': self.rejected,
                'command_mode': self.command_mode, 'bridged_steps': self.bridged_steps}))


def main(argv=None):
    from aux_common.node_util import node_main
    return node_main(PlantNode, 'ros2 run aux_plant plant', __doc__, argv, PARAMETERS)


if __name__ == '__main__':
    sys.exit(main())
