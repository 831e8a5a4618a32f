"""
The Prediction message's converters, the engine speed included.

A forecast round-trips through aux_msgs/Prediction; an empty engine-speed array (older bags, a
predictor that does not forecast it) is 'unknown'; a NaN or a wrong length is one MessageError naming
the field.
"""
from __future__ import annotations

import dataclasses
import math
import types

import numpy as np
import pytest

from aux_common.interfaces import Forecast, PREDICTION_FIELDS
from aux_common.messages import fill_prediction, MessageError, prediction
from aux_msgs.msg import Prediction as PredictionMsg

N = 6


def _forecast(engine_speed=True) -> Forecast:
    k = np.arange(N, dtype=float)
    return Forecast(source='map', stamp_s=40.0, confidence=0.8, distance_m=1200.0, time_from_stamp_s=k,
                    distance_ahead_m=1200.0 + 20.0 * k, v1_heat_to_coolant_w=90e3 + k, v2_charge_air_heat_w=30e3 + k,
                    v3_vehicle_speed_mps=20.0 + 0.1 * k, v4_electrical_load_w=1200.0 + k,
                    fuel_injected=np.array([True, True, False, False, True, True]), ambient_temp_degc=21.5,
                    drive_power_w=np.zeros(N), retarder_power_w=np.zeros(N),
                    engine_speed_rad_per_s=(120.0 + 3.0 * k) if engine_speed else None)


def test_forecast_round_trips_through_the_message():
    fc = _forecast()
    msg = fill_prediction(PredictionMsg(), fc)
    p = prediction(msg, 40.0, 1.0)
    assert p.stamp_s == 40.0 and p.source == 'map' and p.confidence == pytest.approx(0.8)
    assert p.data.v == pytest.approx(np.column_stack([fc.v1_heat_to_coolant_w, fc.v2_charge_air_heat_w,
                                                      fc.v3_vehicle_speed_mps, fc.v4_electrical_load_w]))
    assert p.data.delta.tolist() == [1.0, 1.0, 0.0, 0.0, 1.0, 1.0]
    assert p.data.ambient_degc == 21.5
    assert p.data.engine_speed_rad_per_s == pytest.approx(120.0 + 3.0 * np.arange(N))
    assert 'engine_speed_rad_per_s' in PREDICTION_FIELDS


def test_empty_engine_speed_is_unknown():
    msg = fill_prediction(PredictionMsg(), _forecast(engine_speed=False))
    assert len(msg.engine_speed_rad_per_s) == 0
    assert prediction(msg, 40.0, 1.0).data.engine_speed_rad_per_s is None


def test_message_without_the_field_is_read_as_before():
    """A Prediction recorded before the field existed (rosbags gives the old definition's attributes)."""
    full = fill_prediction(PredictionMsg(), _forecast())
    old = types.SimpleNamespace(**{name: getattr(full, name) for name in PREDICTION_FIELDS
                                   if name not in ('engine_speed_rad_per_s', 'trusted_horizon_s')})
    p = prediction(old, 40.0, 1.0)
    assert p.data.engine_speed_rad_per_s is None
    assert p.trusted_horizon_s == math.inf     # trusted all the way, as before the field
    assert p.data.v[:, 2] == pytest.approx(20.0 + 0.1 * np.arange(N))


@pytest.mark.parametrize('speed, words', [
    ([120.0, 121.0, float('nan'), 123.0, 124.0, 125.0], 'finite'),
    ([120.0, 121.0, -1.0, 123.0, 124.0, 125.0], '>= 0'),
    ([120.0, 121.0, 122.0], '3 samples, the time grid 6'),
])
def test_bad_engine_speed_is_one_message_error(speed, words):
    msg = fill_prediction(PredictionMsg(), _forecast())
    msg.engine_speed_rad_per_s = speed
    with pytest.raises(MessageError, match='engine_speed_rad_per_s') as err:
        prediction(msg, 40.0, 1.0)
    assert words in str(err.value) and '\n' not in str(err.value)


def test_trusted_horizon_round_trips_and_nan_or_negative():
    msg = fill_prediction(PredictionMsg(), dataclasses.replace(_forecast(), trusted_horizon_s=42.0))
    assert msg.trusted_horizon_s == 42.0 and prediction(msg, 40.0, 1.0).trusted_horizon_s == 42.0
    assert prediction(fill_prediction(PredictionMsg(), _forecast()), 40.0, 1.0).trusted_horizon_s == math.inf
    msg.trusted_horizon_s = float('nan')
    assert prediction(msg, 40.0, 1.0).trusted_horizon_s == math.inf
    msg.trusted_horizon_s = -3.0
    with pytest.raises(MessageError, match='trusted_horizon_s') as err:
        prediction(msg, 40.0, 1.0)
    assert '\n' not in str(err.value)


def test_a_bag_recorded_with_the_old_definition_is_read_with_the_field_as_inf(tmp_path):
    """A results bag whose Prediction definition predates trusted_horizon_s (rosbags reads the bag's own)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_types_from_msg, get_typestore, Stores

    from aux_common.bagio import aux_msgs_dir, read_messages
    text = (aux_msgs_dir() / 'Prediction.msg').read_text()
    old_text = '\n'.join(line for line in text.splitlines() if 'trusted_horizon_s' not in line) + '\n'
    assert old_text != text
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(old_text, 'aux_msgs/msg/Prediction'))
    cls = store.types['aux_msgs/msg/Prediction']
    fc = _forecast()
    fields = {name: value for name, value in fc.message_fields().items() if name != 'trusted_horizon_s'}
    fields = {k: (np.asarray(v, dtype=bool if k == 'fuel_injected' else float) if isinstance(v, np.ndarray) else v)
              for k, v in fields.items()}
    Time = store.types['builtin_interfaces/msg/Time']
    Header = store.types['std_msgs/msg/Header']
    msg = cls(header=Header(stamp=Time(sec=40, nanosec=0), frame_id=''), **fields)
    with Writer(tmp_path / 'old', version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection('/predictor/prediction', 'aux_msgs/msg/Prediction', typestore=store)
        writer.write(conn, 40_000_000_000, store.serialize_cdr(msg, 'aux_msgs/msg/Prediction'))
    (topic, _, read), = list(read_messages(tmp_path / 'old'))
    assert topic == '/predictor/prediction' and not hasattr(read, 'trusted_horizon_s')
    p = prediction(read, 40.0, 1.0)
    assert p.trusted_horizon_s == math.inf
    assert p.data.v[:, 0] == pytest.approx(fc.v1_heat_to_coolant_w)


def test_a_forecast_shorter_than_the_horizon_ends_with_the_route():
    """Padded as the in-process loop pads it (last sample held, fuel injected), its end marked; a full one is not."""
    fc = _forecast()
    msg = fill_prediction(PredictionMsg(), fc)
    p = prediction(msg, 40.0, 1.0, n_steps=N + 3)
    assert len(p.data) == N + 3 and p.data.end_step == N
    np.testing.assert_array_equal(p.data.v[N:], np.tile(p.data.v[N - 1], (3, 1)))
    np.testing.assert_array_equal(p.data.delta, [1, 1, 0, 0, 1, 1, 1, 1, 1])
    np.testing.assert_array_equal(p.data.engine_speed_rad_per_s[N:], [fc.engine_speed_rad_per_s[-1]] * 3)
    # the controller's window from the stamp keeps the mark where the route ends
    assert p.data.window(2, N + 3).end_step == N - 2
    for n_steps in (None, N, N - 2):
        full = prediction(msg, 40.0, 1.0, n_steps=n_steps)
        assert len(full.data) == N and full.data.end_step is None
