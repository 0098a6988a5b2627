#!/usr/bin/env python3
"""The probe accuracy rays of the README and their error statistics.

    python3 docs/probe_accuracy.py rays > rays.csv
    skyscatter probe --precision f32 --method direct < rays.csv > direct.csv
    skyscatter probe --precision f32 < rays.csv > tables.csv
    python3 docs/probe_accuracy.py compare direct.csv tables.csv

Rays (Earth, 10 080): 12 altitudes from 1 m to 59.9 km; mu at the geometric horizon
mu_h = -sqrt(1 - (R/r)^2) +- 1e-4 and +- 1e-3 and 16 others evenly spread over (-1, 1);
14 sun elevations from -11.5 to 90 degrees; nu at 1/6, 1/2 and 5/6 of its range for that
(mu, mu_s). Statistics: |tables / direct - 1| per band, pooled over bands, over the values
>= 1e-3 of their column's maximum; medians, p95 and maxima.
"""
import csv
import math
import sys

BOTTOM_KM, TOP_KM = 6360.0, 6420.0
ALTITUDES_KM = [0.001, 0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 15.0, 20.0, 30.0, 45.0, 59.9]
SUN_DEGREES = [-11.5, -8, -6, -4, -2, -1, 0, 1, 2, 4, 5.7, 10, 30, 90]
OTHER_MU = [-0.97 + 1.94 * k / 15 for k in range(16)]
NU_FRACTIONS = [1 / 6, 1 / 2, 5 / 6]
COLUMNS = ["transmittance", "rayleigh", "mie"]
BANDS = "rgb"


def rays():
    out = csv.writer(sys.stdout, lineterminator="\n")
    out.writerow(["r_km", "mu", "mu_s", "nu"])
    for h in ALTITUDES_KM:
        r = BOTTOM_KM + h
        mu_h = -math.sqrt(max(0.0, 1.0 - (BOTTOM_KM / r) ** 2))
        mus = [mu_h + d for d in (-1e-3, -1e-4, 1e-4, 1e-3)] + OTHER_MU
        for mu in mus:
            for sun in SUN_DEGREES:
                mu_s = math.sin(math.radians(sun))
                spread = math.sqrt(max(0.0, (1 - mu * mu) * (1 - mu_s * mu_s)))
                lo, hi = mu * mu_s - spread, mu * mu_s + spread
                for f in NU_FRACTIONS:
                    out.writerow([f"{r:.6f}", f"{mu:.9f}", f"{mu_s:.9f}", f"{lo + f * (hi - lo):.9f}"])


def quantile(xs, p):
    xs = sorted(xs)
    if not xs:
        return float("nan")
    return xs[min(len(xs) - 1, int(p * (len(xs) - 1) + 0.5))]


def compare(direct_path, tables_path):
    direct = list(csv.DictReader(open(direct_path)))
    tables = list(csv.DictReader(open(tables_path)))
    assert len(direct) == len(tables), "the two files hold different rays"
    for subset, keep in [("all suns", lambda row: True),
                         ("sun >= 5.7 deg up", lambda row: float(row["mu_s"]) >= math.sin(math.radians(5.6)))]:
        print(f"## {subset}")
        for col in COLUMNS:
            errors = []
            for band in BANDS:
                key = f"{col}_{band}"
                top = max(float(d[key]) for d in direct)
                for d, t in zip(direct, tables):
                    x = float(d[key])
                    if keep(d) and x >= 1e-3 * top:
                        errors.append(abs(float(t[key]) / x - 1.0))
            print(f"{col:<14} n {len(errors):6d}  median {quantile(errors, 0.5):.2e}  "
                  f"p95 {quantile(errors, 0.95):.2e}  max {max(errors):.3g}")


if __name__ == "__main__":
    if sys.argv[1:2] == ["rays"]:
        rays()
    elif sys.argv[1:2] == ["compare"] and len(sys.argv) == 4:
        compare(sys.argv[2], sys.argv[3])
    else:
        sys.exit(__doc__)
