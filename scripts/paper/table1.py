#!/usr/bin/env python3
"""Table I of the paper against this suite's wake model: can one constant (or any mu, sigma)
reproduce it? Prints the figures docs/paper_table1.md quotes.

Table I (Raven pair, kappa = 0.25, rho = 0, 20 s): total -35.2 / -155.2, max -0.3 / -0.3,
min -2.1 / -9.8 (front / rear). Under rho = 0 a nominal step never lets E rise, so "max" is
the start's E (line abreast, 1.4 m apart, x = 0) and "min" the best seat reached.

In the model E = g(x) e0(y) for one source, with g(x) = 2 exp(-(x + mu)^2 / 2 sigma^2) and
e0(y) = kappa |m0(y)| - w0(y) the span part (scaled by any constant c on W and M alike).
"""

from __future__ import annotations

import math
import sys

import yaml
from scipy.optimize import minimize_scalar

import scipy_problem1 as sp

PAPER = {"total": (-35.2, -155.2), "max": (-0.3, -0.3), "min": (-2.1, -9.8)}


def figures(pair_yaml: str) -> dict:
    with open(pair_yaml) as f:
        doc = yaml.safe_load(f)
    p = sp.Params.from_yaml(doc["params"])
    wake = sp.Wake(p)
    spacing = doc["line_abreast"]["spacing_m"]

    def e0(y: float) -> float:  # E / g at the peak's streamwise station
        w, m, *_ = wake.effect(p.b, -p.mu, y)
        return (p.kappa * abs(m) - w) / 2.0

    seat = minimize_scalar(e0, bounds=(p.b, 4 * p.b), method="bounded",
                           options={"xatol": 1e-10})
    y_seat, e_seat = seat.x, 2 * seat.fun  # E at the seat, g = 2
    e_start_ours = wake.effect(p.b, 0.0, spacing)[0] * -1 + p.kappa * abs(
        wake.effect(p.b, 0.0, spacing)[1])
    span_ratio = e0(y_seat) / e0(spacing)  # seat vs the start's lateral offset, same g
    # Rear: E_seat / E_start = (2 / g(0)) * span_ratio  =>  g(0)/2 = exp(-mu^2 / 2 sigma^2).
    rear_g0 = span_ratio * PAPER["max"][1] / PAPER["min"][1]
    # Front at the rear's seat: E_front / E_rear = g(+mu) / g(-mu) = exp(-mu^2/2sigma^2)^4.
    front_g0 = (PAPER["min"][0] / PAPER["min"][1]) ** 0.25
    sigma_rear = p.mu / math.sqrt(2 * math.log(1 / rear_g0))
    sigma_front = p.mu / math.sqrt(2 * math.log(1 / front_g0))
    return {
        "mu_m": p.mu, "sigma_m": p.sigma, "y_seat_over_b": y_seat / p.b,
        "E_seat_ours": e_seat, "E_start_ours": e_start_ours,
        "c_from_min_rear": PAPER["min"][1] / e_seat,
        "c_from_max": PAPER["max"][1] / e_start_ours,
        "span_ratio_seat_over_start": span_ratio,
        "sigma_over_mu_from_rear": sigma_rear / p.mu,
        "sigma_over_mu_from_front": sigma_front / p.mu,
        "paper_total_over_min_s": (PAPER["total"][0] / PAPER["min"][0],
                                   PAPER["total"][1] / PAPER["min"][1]),
    }


def main() -> int:
    path = sys.argv[1] if len(sys.argv) > 1 else "config/pair.yaml"
    for k, v in figures(path).items():
        print(f"{k}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
