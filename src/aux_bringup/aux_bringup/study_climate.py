"""
The ambient temperature from an hourly climate file: the file, and the cases a study draws from it.

The hourly air temperature of Germany in 2017 (TUMFTM/TruckBatteryDesign; doc/sources.md section
14; not shipped, doc/studies.md section 1): one case per month and departure hour at that hour's
mean over the month (weighted by the month's days), or a sampled mission profile of departures
drawn from the calendar. Pure Python, no rclpy.
"""
from __future__ import annotations

import calendar
import os
import pathlib

import numpy as np

from aux_bringup.study_spec import StudySpecError

CLIMATE_YEAR = 2017


CLIMATE_SOURCE = ('https://github.com/TUMFTM/TruckBatteryDesign, '
                  'Step4_lifetime_simulation/Inputs/Climate_Germany_2017.csv')


def climate_file_default() -> pathlib.Path | None:
    """
    The hourly Germany 2017 climate file where this machine has it, else None.

    It is not redistributed with the workspace (its repository names no licence): $AUX_CLIMATE_FILE, or
    the copy in a `shared/data` folder beside the workspace.
    """
    env = os.environ.get('AUX_CLIMATE_FILE')
    if env:
        return pathlib.Path(env)
    root = os.environ.get('AUX_STACK_ROOT')
    if root:
        path = (pathlib.Path(root).parent / 'shared' / 'data' / 'TUMFTM-TruckBatteryDesign'
                / 'Step4_lifetime_simulation' / 'Inputs' / 'Climate_Germany_2017.csv')
        if path.is_file():
            return path
    return None


def read_climate(path) -> np.ndarray:
    """The hourly temperatures [degC] of a climate file (columns t [s from 1 Jan 00:00], T [degC]; 8760 rows)."""
    path = pathlib.Path(path)
    try:
        data = np.loadtxt(path, delimiter=',', skiprows=1, ndmin=2, encoding='utf-8-sig')
    except (OSError, ValueError) as exc:
        raise StudySpecError(f'{path}: cannot read the climate file (columns t,T): {exc}') from None
    if data.shape[1] < 2 or data.shape[0] < 8760:
        raise StudySpecError(f'{path}: a climate file holds 8760 hourly rows of t,T; found {data.shape[0]}')
    t, temp = data[:8760, 0], data[:8760, 1]
    if not np.all(np.isfinite(temp)) or not np.allclose(np.diff(t), 3600.0):
        raise StudySpecError(f'{path}: climate rows must be finite and 3600 s apart')
    return temp


def climate_cases(temps: np.ndarray, months, hours, samples: int | None = None, seed: int = 0) -> list[tuple]:
    """
    The ambient cases (degC, weight, label, month, departure hour) of hourly temperatures ``temps``.

    Without ``samples``: each month of ``months`` and hour of ``hours`` at that hour's mean over the
    month, weighted by the month's days (the calendar), the hours alike. With ``samples`` N: N
    departures, each on a day drawn uniformly from the calendar days of ``months`` and at an hour
    drawn from ``hours``, at that hour's temperature; each weighs 1/N.
    """
    days = [calendar.monthrange(CLIMATE_YEAR, m)[1] for m in range(1, 13)]
    first_day = np.cumsum([0] + days)
    if samples is not None:
        rng = np.random.default_rng(seed)
        pool = [(m, d) for m in months for d in range(days[m - 1])]
        cases = []
        for _ in range(samples):
            m, d = pool[int(rng.integers(len(pool)))]
            h = hours[int(rng.integers(len(hours)))]
            degc = float(temps[(first_day[m - 1] + d) * 24 + h])
            cases.append((round(degc, 3), 1.0 / samples, f'{CLIMATE_YEAR}-{m:02d}-{d + 1:02d} {h:02d}h', m, h))
        return cases
    cases = []
    total = sum(days[m - 1] for m in months) * len(hours)
    for m in months:
        rows = temps[first_day[m - 1] * 24:first_day[m] * 24].reshape(-1, 24)
        for h in hours:
            cases.append((round(float(np.mean(rows[:, h])), 3), days[m - 1] / total,
                          f'{calendar.month_abbr[m]} {h:02d}h', m, h))
    return cases
