"""
The call shapes every package shares: a plant, a controller and a forecaster, and the data that passes between them.

* plant: :class:`PlantModel` (``reset``, ``step(dt_s, sample, command) -> PlantOutput``), implemented
  by the truth plant (``aux_plant.plant.Plant``) and by the control-design model run as a plant
  (``aux_bringup.model_plant.ModelPlant``); its input :class:`VehicleSample` (validated), its command
  (u1, u2, u3, checked by :func:`check_command`) and its output :class:`PlantOutput` (the fields of
  aux_msgs/PlantState and bookkeeping extras);
* controller: :class:`Controller`, implemented by every controller kind of aux_controller, fed a
  :class:`PlantSnapshot` and a :class:`Prediction`, answering :class:`Command` and :class:`ControllerStatus`;
* forecaster: :class:`Forecaster` (``forecast(time_grid_s, ForecastStart) -> Forecast``), implemented by
  the predictor's map and oracle forecasters.

Pure Python: no rclpy.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Mapping, Protocol, Sequence

import numpy as np

from aux_common.signals import ExternalSeries, VehicleTrace


# ------------------------------------------------------------------------------------------------
# The plant

class PlantInputError(ValueError):
    """A vehicle sample or command the plant cannot use; the message names the field."""


SAMPLE_FIELDS = ('speed_mps', 'engine_speed_rad_per_s', 'engine_heat_to_coolant_w', 'retarder_heat_w',
                 'charge_air_heat_w', 'fuel_injected', 'ambient_temp_degc', 'electrical_load_w')
# Plausibility limits of a heavy truck's sample (estimates, generous): a value outside is a bad
# input (a unit slip such as rpm for rad/s, or a corrupt message), not a state to simulate.
SAMPLE_LIMITS = {
    'speed_mps': (0.0, 70.0),                      # 252 km/h
    'engine_speed_rad_per_s': (0.0, 500.0),        # 4775 rpm; truck diesels stop near 2500 rpm
    'engine_heat_to_coolant_w': (0.0, 5e6),        # 10 x a 500 kW engine's coolant heat
    'retarder_heat_w': (0.0, 5e6),                 # 8 x a 600 kW hydrodynamic retarder
    'charge_air_heat_w': (0.0, 5e6),
    'ambient_temp_degc': (-60.0, 60.0),            # beyond the recorded extremes of inhabited places
    'electrical_load_w': (0.0, 1e6),
}


@dataclasses.dataclass(frozen=True)
class VehicleSample:
    """The VehicleTrace / VehicleState fields the plant needs at one instant (held over the step)."""

    speed_mps: float = 0.0
    engine_speed_rad_per_s: float = 0.0
    engine_heat_to_coolant_w: float = 0.0
    retarder_heat_w: float = 0.0
    charge_air_heat_w: float = 0.0
    fuel_injected: bool = False
    ambient_temp_degc: float = 20.0
    electrical_load_w: float = math.nan   # NaN: use electrical.default_load_w

    def __post_init__(self):
        for name in SAMPLE_FIELDS:
            if name == 'fuel_injected':
                continue
            value = getattr(self, name)
            if name == 'electrical_load_w' and isinstance(value, (float, np.floating)) and math.isnan(value):
                continue   # NaN: the default load (documented)
            if not isinstance(value, (int, float, np.floating, np.integer)) or not math.isfinite(value):
                raise PlantInputError(f'vehicle sample {name} must be a finite number'
                                      f'{" (or NaN for the default)" if name == "electrical_load_w" else ""}, '
                                      f'got {value!r}')
        for name, (lo, hi) in SAMPLE_LIMITS.items():
            value = getattr(self, name)
            if lo == 0.0 and value < 0:
                raise PlantInputError(f'vehicle sample {name} must be >= 0, got {value!r}')
            if not lo <= value <= hi:   # False for the NaN load, which means the default
                if name == 'electrical_load_w' and math.isnan(value):
                    continue
                raise PlantInputError(f'vehicle sample {name} = {value!r} is outside the plausible range '
                                      f'[{lo:g}, {hi:g}]')
        fuel = self.fuel_injected
        if not (isinstance(fuel, (bool, np.bool_)) or (isinstance(fuel, (int, np.integer)) and fuel in (0, 1))):
            raise PlantInputError(f'vehicle sample fuel_injected must be true or false, got {fuel!r}')

    @classmethod
    def from_trace(cls, trace: VehicleTrace, k: int) -> 'VehicleSample':
        return cls(**{name: (bool(getattr(trace, name)[k]) if name == 'fuel_injected'
                             else float(getattr(trace, name)[k])) for name in SAMPLE_FIELDS})

    @classmethod
    def from_message(cls, msg, electrical_load_w: float = math.nan) -> 'VehicleSample':
        """
        From an aux_msgs/VehicleState message (or any object with those attributes).
        The message has no electrical load, so it is passed separately (NaN: the default load).
        """
        values = {name: getattr(msg, name) for name in SAMPLE_FIELDS if hasattr(msg, name)}
        values['fuel_injected'] = bool(values.get('fuel_injected', False))
        values.setdefault('electrical_load_w', electrical_load_w)
        return cls.from_mapping(values)

    @classmethod
    def from_mapping(cls, values: Mapping[str, object]) -> 'VehicleSample':
        """From a dict or any message-like mapping of the VehicleState fields (extra keys ignored)."""
        return cls(**{name: values[name] for name in SAMPLE_FIELDS if name in values})


def check_command(command) -> tuple[float, float, float] | None:
    """Validate a (u1, u2, u3) command; None passes through (reference behaviour)."""
    if command is None:
        return None
    if type(command) is tuple and len(command) == 3:   # the usual case, already checked: as it is
        a, b, c = command
        if type(a) is float and type(b) is float and type(c) is float and \
                0.0 <= a <= 1.0 and 0.0 <= b <= 1.0 and 0.0 <= c <= 1.0:
            return command
    try:
        u = tuple(float(c) for c in command)
    except (TypeError, ValueError):
        raise PlantInputError(f'command must be (u1, u2, u3) numbers or None, got {command!r}') from None
    if len(u) != 3:
        raise PlantInputError(f'command must have 3 values (u1 pump, u2 fan, u3 generator), got {len(u)}')
    for name, c in zip(('u1 pump', 'u2 fan', 'u3 generator'), u):
        if not math.isfinite(c) or c < -1e-9 or c > 1.0 + 1e-9:
            raise PlantInputError(f'command {name} must lie in [0, 1], got {c!r}')
    return tuple(min(max(c, 0.0), 1.0) for c in u)


@dataclasses.dataclass(frozen=True)
class PlantOutput:
    """Plant state after a step: the PlantState message fields plus bookkeeping extras."""

    time_s: float
    drive_variant: str
    coolant_temp_degc: float          # engine-outlet coolant (x1 + ambient)
    soc: float
    engine_block_temp_degc: float
    retarder_temp_degc: float
    radiator_temp_degc: float         # coolant leaving the radiator
    thermostat_opening: float
    coolant_flow_kg_per_s: float
    radiator_coolant_flow_kg_per_s: float
    air_flow_kg_per_s: float
    heat_to_coolant_w: float          # conducted into the coolant from engine metal and retarder (end of step)
    radiator_heat_w: float            # mean over the step
    pump_speed: float
    fan_speed: float
    fan_clutch_engagement: float      # NaN in the electric variant
    pump_power_w: float               # mean over the step: shaft (mechanical) or electrical (electric)
    fan_power_w: float                # mean over the step: clutch input (mechanical) or electrical (electric)
    generator_power_w: float
    generator_input_power_w: float
    electrical_load_w: float          # other consumers (v4)
    buffer_power_w: float             # positive = charging
    aux_power_from_engine_w: float    # mean over the step
    energy_from_engine_j: float       # accumulated while fuel is injected
    fallback_active: bool
    fallback_reason: str
    engine_coolant_rise_k: float = math.nan        # outlet minus inlet across the engine jacket
    coolant_flow_floor_kg_per_s: float = math.nan  # least flow the engine needs now (0 with the engine stopped)
    retarder_heat_accepted_w: float = math.nan     # retarder heat taken by the cooling system (after derating)
    retarder_derating: float = math.nan            # share of the requested retarder braking refused
    retarder_oil_derating: float = math.nan        # share refused for the retarder oil temperature
    service_brake_power_w: float = math.nan        # refused retarder braking, taken by the service brakes
    # extras (not in the message)
    ambient_temp_degc: float = math.nan
    x1_k: float = math.nan            # coolant minus ambient [K]
    heat_input_w: float = math.nan    # engine + accepted retarder heat emission, mean over the step (v1 as measured)
    unserved_power_w: float = 0.0
    buffer_loss_w: float = 0.0
    heat_in_j: float = 0.0            # accumulated engine + retarder heat
    heat_rejected_j: float = 0.0      # accumulated radiator heat
    stored_heat_change_j: float = 0.0  # change of the control volumes' sensible heat since reset
    generator_overridden: bool = False
    generator_command: float = math.nan   # u3 as applied: generator output over its rating (0..1)


# The aux_msgs/msg/PlantState fields (besides the header), in the message's order.
PLANT_STATE_FIELDS = (
    'drive_variant', 'coolant_temp_degc', 'soc', 'engine_block_temp_degc', 'retarder_temp_degc',
    'radiator_temp_degc', 'thermostat_opening', 'coolant_flow_kg_per_s', 'radiator_coolant_flow_kg_per_s',
    'air_flow_kg_per_s', 'heat_to_coolant_w', 'radiator_heat_w', 'pump_speed', 'fan_speed',
    'fan_clutch_engagement', 'pump_power_w', 'fan_power_w', 'generator_power_w', 'generator_input_power_w',
    'electrical_load_w', 'buffer_power_w', 'aux_power_from_engine_w', 'energy_from_engine_j',
    'fallback_active', 'fallback_reason', 'engine_coolant_rise_k', 'coolant_flow_floor_kg_per_s',
    'retarder_heat_accepted_w', 'retarder_derating', 'retarder_oil_derating', 'service_brake_power_w')


def plant_state_fields(out: 'PlantOutput') -> dict:
    """The PlantState message fields of an output (plain floats, bools and strings)."""
    return {name: getattr(out, name) for name in PLANT_STATE_FIELDS}


ARRAY_FIELDS = tuple(f.name for f in dataclasses.fields(PlantOutput) if f.name not in
                     ('drive_variant', 'fallback_reason'))


class PlantModel(Protocol):
    """
    A plant stepped in time.
    The truth plant and the control-design model share this shape, so a closed loop, a test or a
    benchmark can swap them and measure the mismatch.
    """

    variant: str                  # 'electric' (pump and fan commanded) or 'mechanical' (the reference truck)
    generator_max_power_w: float  # [W] electrical output at u3 = 1
    buffer_capacity_j: float      # [J] usable energy of the buffer (soc 0..1)

    def reset(self, coolant_temp_degc: float | None = None, soc: float | None = None,
              ambient_temp_degc: float = 20.0, time_s: float = 0.0) -> None: ...

    def step(self, dt_s: float, sample: VehicleSample, command: Sequence[float] | None = None,
             fallback_reason: str = '') -> PlantOutput: ...


# ------------------------------------------------------------------------------------------------
# The controller

@dataclasses.dataclass(frozen=True)
class PlantSnapshot:
    """What a controller sees of the plant at one instant."""

    time_s: float
    coolant_temp_degc: float
    soc: float
    ambient_temp_degc: float
    v4_electrical_load_w: float = 1200.0   # [W] present electrical load (for the generator's hold level)


@dataclasses.dataclass(frozen=True)
class Command:
    """u1, u2, u3 normalised 0..1 (AuxCommand fields pump_speed, fan_speed, generator_power)."""

    pump_speed: float
    fan_speed: float
    generator_power: float
    mode: str


@dataclasses.dataclass
class ControllerStatus:
    """The fields of aux_msgs/msg/ControllerStatus (header left to the node)."""

    controller: str
    solver: str = ''
    status: str = ''
    success: bool = True
    iterations: int = 0
    solve_time_s: float = 0.0
    predicted_cost_j: float = float('nan')
    fallback_active: bool = False
    fallback_reason: str = ''


@dataclasses.dataclass(frozen=True)
class Prediction:
    """Predicted external variables from ``stamp_s`` on the controller grid (aux_msgs/Prediction)."""

    stamp_s: float          # [s] time the prediction starts from
    data: ExternalSeries       # sample k holds from stamp + k h
    source: str = 'oracle'
    confidence: float = 1.0
    trusted_horizon_s: float = math.inf   # [s] beyond this the forecast is not trusted (Prediction.msg)


class Controller(Protocol):
    """What every controller kind has (aux_controller.factory builds them)."""

    name: str
    drive_variant: str            # the plant it commands: 'electric', or 'mechanical' (nothing commanded)
    uses_prediction: bool         # does update() read the prediction (the loop and the node only make one then)
    solve_times_s: list[float]    # [s] wall time of each solve so far (empty for controllers that do not solve)

    def reset(self) -> None: ...

    def update(self, t_s: float, state: PlantSnapshot, prediction: Prediction | None) -> ControllerStatus: ...

    def command_at(self, t_s: float, state: PlantSnapshot) -> Command | None: ...

    def plan_ahead(self, t_s: float, n: int) -> list[tuple[float, float, float]]: ...

    def status(self) -> ControllerStatus: ...

    def change_supervision(self, settings) -> None:
        """
        Take the supervision settings of ``settings`` (an aux_controller ControllerSettings) from now on.

        The node calls it for an accepted runtime parameter change. A controller without supervision
        settings accepts it and changes nothing; one that cannot change them while it runs raises
        NotImplementedError naming itself. The problem and solver settings must stay as built
        (ValueError otherwise).
        """
        ...


# ------------------------------------------------------------------------------------------------
# The forecaster

# The fields of aux_msgs/msg/Prediction.msg that Forecast carries, in the message's order.
PREDICTION_FIELDS = ('source', 'confidence', 'distance_m', 'time_from_stamp_s', 'distance_ahead_m',
                     'v1_heat_to_coolant_w', 'v2_charge_air_heat_w', 'v3_vehicle_speed_mps',
                     'v4_electrical_load_w', 'fuel_injected', 'ambient_temp_degc', 'engine_speed_rad_per_s',
                     'trusted_horizon_s')


class ForecastError(ValueError):
    """A forecast that cannot be made as asked; the message names the input and the problem."""


@dataclasses.dataclass(frozen=True)
class ForecastStart:
    """Where the forecast starts: the (matched or true) vehicle state at the stamp."""

    stamp_s: float                        # [s] time the forecast starts from (the Prediction header stamp)
    distance_m: float                     # [m] position along the route
    speed_mps: float                      # [m/s] vehicle speed
    ambient_temp_degc: float = 20.0       # [degC] assumed constant over the horizon
    time_s: float = math.nan              # [s] time since the start of the route (the oracle's index)
    confidence: float = 1.0               # [-] 0..1, the matcher's confidence in distance_m
    standstill_s: float = 0.0             # [s] how long the vehicle has been standing still (0 when moving)


@dataclasses.dataclass(frozen=True)
class Forecast:
    """A forecast on the controller's grid; fields as in Prediction.msg plus drive/retarder power."""

    source: str                           # 'map' or 'oracle'
    stamp_s: float                        # [s]
    confidence: float                     # [-] 0..1
    distance_m: float                     # [m] position at the stamp
    time_from_stamp_s: np.ndarray         # [s] grid, from 0, increasing
    distance_ahead_m: np.ndarray          # [m] position at the start of each interval
    v1_heat_to_coolant_w: np.ndarray      # [W] engine + retarder heat into the coolant
    v2_charge_air_heat_w: np.ndarray      # [W]
    v3_vehicle_speed_mps: np.ndarray      # [m/s]
    v4_electrical_load_w: np.ndarray      # [W]
    fuel_injected: np.ndarray             # [bool] delta
    ambient_temp_degc: float              # [degC]
    drive_power_w: np.ndarray             # [W] at the wheels, negative when braking (not in the message)
    retarder_power_w: np.ndarray          # [W] >= 0 (not in the message)
    engine_speed_rad_per_s: np.ndarray | None = None   # [rad/s] crankshaft; None: unknown (empty in the message)
    trusted_horizon_s: float = math.inf   # [s] how far ahead the forecast is trusted; inf: all of it

    def external_variables(self) -> tuple[np.ndarray, np.ndarray]:
        """(v [n, 4] in the control model's EXTERNAL order v1..v4, delta [n] as 0/1 floats)."""
        v = np.column_stack([self.v1_heat_to_coolant_w, self.v2_charge_air_heat_w,
                             self.v3_vehicle_speed_mps, self.v4_electrical_load_w])
        return v, self.fuel_injected.astype(float)

    def message_fields(self) -> dict:
        """The Prediction.msg fields (header excluded), arrays as float64 / bool NumPy arrays."""
        return {name: getattr(self, name) for name in PREDICTION_FIELDS}


class Forecaster(Protocol):
    """Forecasts the external variables over a time grid from where the vehicle is."""

    source: str                   # 'map' or 'oracle'

    def forecast(self, time_grid_s, start: ForecastStart) -> Forecast: ...
