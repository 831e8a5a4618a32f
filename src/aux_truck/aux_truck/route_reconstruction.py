"""
Reconstruction of the paper's three real routes from public facts (no public profile exists).

Control points (towns, junctions and summits with rounded public elevations and coordinates) per
route; altitude between them by a shape-preserving cubic (scipy PchipInterpolator) plus a small
synthetic undulation, coordinates linear between them, speed limits the legal car limits. How and
why: doc/truck.md. Run ``python -m aux_truck.route_reconstruction`` to rewrite the bundled CSV files.
"""
from __future__ import annotations

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.ndimage import uniform_filter1d

from aux_common.signals import Route
from aux_truck.routes import ROUTES_DIR, write_route_csv

STEP_M = 100.0  # [m] resolution of the reconstructed profiles
TEXTURE_TAPER_M = 2000.0  # [m] window over which the texture fades in and out at towns and steep descents

# (km, altitude m, latitude, longitude, speed limit km/h from here, stop s, note)
KOBLENZ_TRIER_OUT = [
    (0.0, 65, 50.3660, 7.5870, 50, 0, 'Koblenz-Luetzel, Moselle bank (~65 m)'),
    (2.5, 75, 50.3930, 7.5560, 100, 0, 'AS Koblenz-Nord, on to the A48 (Rhine plain)'),
    (5.0, 90, 50.3850, 7.5150, 130, 0, 'A48 west, foot of the climb to the Maifeld'),
    (10.0, 185, 50.3680, 7.4500, 130, 0, 'AK Koblenz (A48/A61), Maifeld plateau ~185 m'),
    (20.0, 235, 50.3180, 7.3300, 130, 0, 'Polch'),
    (27.0, 300, 50.3300, 7.2400, 130, 0, 'AS Mayen ~300 m'),
    (33.0, 360, 50.2800, 7.1900, 130, 0, 'climb into the Eifel'),
    (38.0, 445, 50.2350, 7.1350, 130, 0, 'AS Kaisersesch ~445 m'),
    (46.0, 470, 50.2200, 7.0500, 130, 0, 'Eifel plateau'),
    (52.0, 440, 50.2100, 6.9800, 130, 0, 'AS Ulmen ~440 m'),
    (58.0, 500, 50.2000, 6.8900, 130, 0, 'high point of the A48 near Daun ~500 m'),
    (63.0, 480, 50.1900, 6.8300, 130, 0, 'AD Vulkaneifel (A48/A1)'),
    (70.0, 440, 50.1200, 6.8100, 130, 0, 'A1 south, AS Manderscheid'),
    (78.0, 400, 50.0500, 6.8400, 130, 0, 'AS Hasborn ~400 m, top of the descent'),
    (78.6, 392, 50.0450, 6.8430, 80, 0, 'steep descent Hasborn - Wittlich'),
    (79.6, 340, 50.0370, 6.8480, 80, 0, 'descent, ~6 %'),
    (80.6, 282, 50.0280, 6.8520, 80, 0, 'descent, ~7 %'),
    (81.6, 228, 50.0200, 6.8560, 130, 0, 'foot of the descent, Wittlicher Senke'),
    (86.0, 215, 49.9900, 6.8600, 130, 0, 'AD Wittlich (A1/A60) ~215 m'),
    (92.0, 240, 49.9300, 6.8400, 130, 0, 'AS Salmtal'),
    (99.0, 325, 49.8650, 6.7800, 130, 0, 'AS Foehren, Moselle heights ~325 m'),
    (100.4, 318, 49.8560, 6.7720, 60, 0, 'steep descent into the Moselle valley near Schweich (trucks 60 km/h)'),
    (101.4, 262, 49.8480, 6.7650, 60, 0, 'descent, ~6 %'),
    (102.4, 196, 49.8400, 6.7580, 60, 0, 'descent, ~7 %'),
    (103.4, 145, 49.8320, 6.7520, 100, 0, 'foot of the descent'),
    (104.5, 135, 49.8230, 6.7480, 100, 0, 'Moselle bridge Schweich, AD Moseltal (A1/A602) ~135 m'),
    (112.0, 135, 49.7900, 6.6900, 100, 0, 'A602 along the Moselle, Trier-Ehrang'),
    (118.0, 132, 49.7650, 6.6550, 70, 0, 'end of the A602, Trier-Verteilerkreis'),
    (119.5, 130, 49.7580, 6.6420, 50, 0, 'Trier city'),
    (121.0, 130, 49.7520, 6.6270, 50, 30, 'Trier, Roemerbruecke ~130 m: turn round (30 s stop)'),
]

SODERTALJE_GOTHENBURG = [
    (0.0, 20, 59.1720, 17.6300, 70, 0, 'Soedertaelje (Scania), ~20 m'),
    (2.0, 25, 59.1600, 17.6200, 110, 0, 'on to the E4 south'),
    (15.0, 30, 59.0900, 17.5700, 110, 0, 'Jaerna'),
    (40.0, 45, 58.9500, 17.4900, 110, 0, 'Vagnhaerad'),
    (55.0, 55, 58.8300, 17.2200, 110, 0, 'Nykoeping north'),
    (68.0, 20, 58.7500, 17.0000, 110, 0, 'Nykoeping ~20 m'),
    (90.0, 80, 58.7200, 16.4500, 110, 0, 'Stavsjoe'),
    (104.0, 118, 58.6650, 16.3500, 110, 0, 'Kolmaarden, high point of the E4 ~120 m'),
    (108.0, 112, 58.6500, 16.3000, 110, 0, 'top of the Kolmaarden descent'),
    (111.0, 40, 58.6300, 16.2600, 110, 0, 'descent to the Braaviken, ~2.5-3.5 %'),
    (116.0, 25, 58.6100, 16.2200, 110, 0, 'Krokek / Braaviken shore'),
    (128.0, 30, 58.5900, 16.1900, 110, 0, 'Norrkoeping ~30 m'),
    (131.0, 35, 58.5800, 16.1400, 110, 0, 'Norrkoeping west (end of the control-study section)'),
    (170.0, 60, 58.4100, 15.6200, 110, 0, 'Linkoeping ~60 m'),
    (200.0, 95, 58.3200, 15.1300, 110, 0, 'Mjoelby ~95 m'),
    (235.0, 130, 58.2300, 14.6500, 110, 0, 'Oedeshoeg ~130 m'),
    (248.0, 175, 58.1300, 14.5500, 110, 0, 'E4 on the Vaettern ridge'),
    (262.0, 200, 58.0300, 14.4600, 110, 0, 'above Graenna ~200 m'),
    (280.0, 235, 57.8500, 14.3200, 110, 0, 'Huskvarna heights ~235 m'),
    (286.0, 110, 57.8000, 14.2600, 110, 0, 'descent to Joenkoeping at Huskvarna, ~2-3 %'),
    (295.0, 100, 57.7800, 14.1600, 90, 0, 'Joenkoeping ~100 m, on to Rv40 west'),
    (302.0, 225, 57.7600, 14.0700, 110, 0, 'climb out of the Vaettern basin, Joenkoeping airport ~225 m'),
    (318.0, 330, 57.7700, 13.8300, 110, 0, 'South Swedish highlands near Bottnaryd ~330 m'),
    (335.0, 300, 57.7800, 13.5800, 110, 0, 'Hulared'),
    (345.0, 185, 57.7900, 13.4100, 110, 0, 'Ulricehamn valley ~185 m'),
    (360.0, 260, 57.7500, 13.1500, 110, 0, 'Dalsjoefors heights'),
    (380.0, 150, 57.7200, 12.9400, 110, 0, 'Boraas ~150 m'),
    (400.0, 140, 57.6700, 12.5700, 110, 0, 'Bollebygd'),
    (415.0, 75, 57.6900, 12.2900, 110, 0, 'Landvetter'),
    (425.0, 15, 57.6900, 12.0800, 70, 0, 'Moelndal, into Gothenburg'),
    (430.0, 10, 57.7090, 11.9740, 50, 0, 'Gothenburg ~10 m'),
]

UNDULATION = (  # (amplitude m, wavelength m, phase rad) of the synthetic small-scale relief
    (4.0, 3100.0, 0.3), (2.5, 1700.0, 1.9), (1.2, 900.0, 4.1))


def _profile(points, name, undulation_scale, provenance):
    km = np.array([p[0] for p in points]) * 1000.0
    alt = np.array([p[1] for p in points], dtype=float)
    lat = np.array([p[2] for p in points])
    lon = np.array([p[3] for p in points])
    limit = np.array([p[4] for p in points], dtype=float)
    stop = np.array([p[5] for p in points], dtype=float)
    s = np.arange(0.0, km[-1] + 0.5 * STEP_M, STEP_M)
    s[-1] = km[-1]
    altitude = PchipInterpolator(km, alt)(s)
    texture = sum(a * np.sin(2.0 * np.pi * s / w + ph) for a, w, ph in UNDULATION)
    # No texture on the steep descents (their shape is set by the control points) nor in town. The
    # mask is smoothed over TEXTURE_TAPER_M, so the texture fades in and out instead of stepping.
    k = np.clip(np.searchsorted(km, s, side='right') - 1, 0, len(km) - 1)
    free = (limit[k] > 70).astype(float)
    free = uniform_filter1d(free, size=int(TEXTURE_TAPER_M / STEP_M) | 1, mode='nearest')
    taper = np.clip(np.minimum(s, km[-1] - s) / 3000.0, 0.0, 1.0)
    altitude = altitude + undulation_scale * texture * free * taper
    stops = np.zeros_like(s)
    for km_i, st in zip(km, stop):
        if st > 0:
            stops[int(np.argmin(np.abs(s - km_i)))] = st
    seg = np.diff(altitude) / np.diff(s)
    grade = np.concatenate([seg, seg[-1:]])
    return Route(name=name, distance_m=s, altitude_m=altitude, grade=grade, speed_limit_mps=limit[k] / 3.6,
                 stop_duration_s=stops, latitude_deg=np.interp(s, km, lat), longitude_deg=np.interp(s, km, lon),
                 provenance=provenance)


def _there_and_back(points):
    """Outbound control points followed by the same road back (mirrored)."""
    total = points[-1][0]
    back = []
    # Limit on the way back: a segment's limit belongs to the row at its start.
    for i in range(len(points) - 2, -1, -1):
        km, alt, lat, lon, _, _, note = points[i]
        limit_back = points[i - 1][4] if i > 0 else points[0][4]
        back.append((2.0 * total - km, alt, lat, lon, limit_back, 0, 'return: ' + note))
    return list(points) + back


COMMON_NOTE = ('Reconstructed from public facts, NOT measured: no public altitude profile of this road exists '
               '(the paper used a Scania database). Control points: towns, junctions and summits with rounded public '
               'elevations and coordinates; altitude between them by a PCHIP cubic plus a synthetic undulation of a '
               'few metres; coordinates an approximate straight-line polyline through the real towns. '
               'Speed limits are legal car limits (130 = unrestricted German Autobahn); the driver caps at 89 km/h.')


def build_routes() -> dict[str, Route]:
    kt = _profile(_there_and_back(KOBLENZ_TRIER_OUT), 'koblenz_trier', 0.25,
                  'koblenz_trier: Koblenz - Trier - Koblenz (the paper, section 2.1), A48 / A1 / A602, 242 km.\n'
                  + COMMON_NOTE + '\nSteep sections: the A1 descent Hasborn - Wittlich (~6-7 %) and the descent '
                  'from the Foehren heights into the Moselle valley at Schweich (~6-7.5 %), the Schweich one signed '
                  '60 km/h '
                  'for trucks here; climbs Koblenz - Eifel (65 -> 500 m).\nControl points (km, m, place): '
                  + '; '.join(f'{p[0]:g} {p[1]} {p[6]}' for p in KOBLENZ_TRIER_OUT))
    sg = _profile(SODERTALJE_GOTHENBURG, 'sodertalje_gothenburg', 0.3,
                  'sodertalje_gothenburg: Soedertaelje - Joenkoeping - Gothenburg (the paper, section 2.1), '
                  'E4 then Rv40, 430 km.\n' + COMMON_NOTE + '\nMostly flat with moderate climbs (at most ~3.5 %: '
                  'Kolmaarden, Huskvarna, out of Joenkoeping onto the highlands).\nControl points (km, m, place): '
                  + '; '.join(f'{p[0]:g} {p[1]} {p[6]}' for p in SODERTALJE_GOTHENBURG))
    norr = [p for p in SODERTALJE_GOTHENBURG if p[0] <= 131.0]
    sn = _profile(norr, 'sodertalje_norrkoping', 0.3,
                  'sodertalje_norrkoping: Soedertaelje - Norrkoeping on the E4, 131 km (the paper, section 4.3, '
                  'control case study); the first part of sodertalje_gothenburg.\n' + COMMON_NOTE)
    return {'koblenz_trier': kt, 'sodertalje_gothenburg': sg, 'sodertalje_norrkoping': sn}


def main() -> None:
    ROUTES_DIR.mkdir(parents=True, exist_ok=True)
    for name, route in build_routes().items():
        write_route_csv(route, ROUTES_DIR / f'{name}.csv')
        print(f'{name}: {route.length_m / 1000:.1f} km, altitude {route.altitude_m.min():.0f}-'
              f'{route.altitude_m.max():.0f} m, grade {100 * route.grade.min():.1f} .. {100 * route.grade.max():.1f} %')


if __name__ == '__main__':
    main()
