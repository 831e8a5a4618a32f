"""What the in-process loop's oracle tells the controller (aux_bringup.closed_loop.oracle_predictions)."""
import numpy as np

from aux_bringup.closed_loop import oracle_predictions, RoadData
from aux_common.signals import ExternalSeries


def coasting_road(n):
    """A road whose external variables differ at every step and that ends coasting (delta = 0 at the end)."""
    k = np.arange(n, dtype=float)
    v = np.column_stack([70e3 + 10.0 * k, 2e3 + k, 22.0 - 0.01 * k, 1200.0 + k])
    delta = np.where(k < n // 2, 1.0, 0.0)
    return RoadData(trace=None, external=ExternalSeries(v, delta, 25.0))


def test_the_oracle_is_the_road_itself_within_the_route():
    road = coasting_road(100)
    p = oracle_predictions(road, 30)(10, 10.0)
    assert p.stamp_s == 10.0 and p.source == 'oracle'
    assert np.array_equal(p.data.v, road.external.v[10:40])
    assert np.array_equal(p.data.delta, road.external.delta[10:40])
    assert p.data.ambient_degc == 25.0


def test_past_the_route_end_the_oracle_holds_the_last_sample_with_fuel_injected():
    """
    After arrival there is no free energy: the padding past the end says delta = 1.

    The road ends coasting, so a padding that held the last delta (0) would let the controller plan free charging
    after arrival.
    """
    road = coasting_road(100)
    p = oracle_predictions(road, 30)(90, 90.0)
    assert len(p.data.delta) == 30
    assert np.array_equal(p.data.delta[:10], road.external.delta[90:])   # the road's own (coasting) flags
    assert not p.data.delta[:10].any()
    assert np.all(p.data.delta[10:] == 1.0)                             # past the end: fuel injected
    assert np.array_equal(p.data.v[:10], road.external.v[90:])
    assert np.all(p.data.v[10:] == road.external.v[-1])                 # the last sample held
