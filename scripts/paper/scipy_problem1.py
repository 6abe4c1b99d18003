#!/usr/bin/env python3
"""The paper's method, independently: Problem 1 on the exact next-state constraint solved with
SciPy's SLSQP, the violation check, and Problem 2 (Beaver et al., Sec. "Crazy Swarm": "we
solved Problem 1 for each UAV using the SciPy optimization package. If the resulting solution
violates any constraints, we subsequently solve the relaxed Problem 2").

The wake model is the suite's (crates/model/src/vortex.rs, wake.rs, drag.rs), ported to plain
Python from the formulas, not from the Rust code paths: the general span integrals of the cored
vortex (U, V), the streamwise Gaussian peaking behind the source, the range cut-offs and the C1
spanwise fade. Units SI: W in m^2/s, M in m^3/s, E = kappa |M| - W in m^2/s.

Problem 1 at each step, for each agent (others advanced at their assumed speeds):

    min ((v - v*)/(v_max - v_min))^2 + (omega/omega_max)^2
    s.t. E(p+, t + tau) - E(p, t) <= rho_eff * tau,
         p+ = p + v tau (cos th_m, sin th_m), th_m = th + omega tau / 2,
         v in [v_lo, v_hi] (accel_max), omega in the heading band and rate limit,

with tau = dt (or controller.horizon_s when longer) and rho_eff = rho scaled by the seat
target when one is set: the same definitions as `controller.constraint: next_state`.

    scipy_problem1.py SCENARIO --duration 20 --out traj.csv [--start start.json]
                      [--set controller.rho=0 ...] [--jac analytic|fd]
    scipy_problem1.py --analyse traj.csv          # the line-abreast figures of any trajectory

--start takes the scenario's start as `cargo run -p sim --example paper_step -- SCENARIO
--initial` prints it (the Rust line's seeded jitter); without it the line is placed without
jitter. Prints the mean solve time per agent-step (Problem 1 + check + Problem 2, no I/O).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from dataclasses import dataclass

import yaml
from scipy.optimize import brentq, minimize, minimize_scalar

# --------------------------------------------------------------------------- model


@dataclass
class Params:
    b: float
    gamma: float
    omega_core: float
    mu: float
    sigma: float
    kappa: float
    c1: float
    c2: float
    lift: float
    upwash_gain: float
    v_min: float
    v_max: float
    omega_max: float
    accel_max: float | None
    sigma_cutoff: float
    span_cutoff_b: float
    taper_b: float

    @staticmethod
    def from_yaml(d: dict) -> "Params":
        return Params(
            b=d["b"], gamma=d["gamma"], omega_core=d["omega_core"], mu=d["mu"],
            sigma=d["sigma"], kappa=d["kappa"], c1=d["c1"], c2=d["c2"], lift=d["lift"],
            upwash_gain=d.get("upwash_gain", 1.0), v_min=d["v_min"], v_max=d["v_max"],
            omega_max=d["omega_max"], accel_max=d.get("accel_max"),
            sigma_cutoff=d.get("sigma_cutoff", 6.0), span_cutoff_b=d.get("span_cutoff_b", 20.0),
            taper_b=d.get("taper_b", 5.0),
        )


class Vortex:
    """u(r) = Gamma/(2 pi r) outside the core r*, Omega r inside; U, V its span integrals."""

    def __init__(self, gamma: float, omega: float):
        self.omega = omega
        self.rs = math.sqrt(gamma / (2 * math.pi * omega))
        self.k = gamma / (2 * math.pi)

    def u(self, r: float) -> float:
        return self.k / r if abs(r) >= self.rs else self.omega * r

    def U(self, r: float) -> float:  # int_0^r u
        a = abs(r)
        if a >= self.rs:
            return self.k / 2 + self.k * math.log(a / self.rs)  # U(r*) = Gamma/4pi = k/2
        return 0.5 * self.omega * r * r

    def V(self, r: float) -> float:  # int_0^r s u(s)
        a = abs(r)
        if a >= self.rs:
            return math.copysign(self.omega * self.rs ** 3 / 3 + self.k * (a - self.rs), r)
        return self.omega * r ** 3 / 3


class Wake:
    def __init__(self, p: Params):
        self.p = p
        self.vortex = Vortex(p.gamma, p.omega_core)
        self.y_in = (p.span_cutoff_b - p.taper_b) * p.b
        self.y_out = p.span_cutoff_b * p.b

    def effect(self, bi: float, x: float, y: float):
        """(w, m, dw/dx, dw/dy, dm/dx, dm/dy) on a receiver of half span bi at (x forward,
        y left) in the source's frame."""
        p, vt = self.p, self.vortex
        d = x + p.mu  # the streamwise Gaussian peaks behind the source, at x = -mu
        if abs(d) > p.sigma_cutoff * p.sigma or abs(y) >= self.y_out:
            return (0.0,) * 6
        g = 2 * math.exp(-d * d / (2 * p.sigma ** 2))
        dg = -d / p.sigma ** 2 * g
        ay = abs(y)
        if ay <= self.y_in:
            s, ds = 1.0, 0.0
        else:
            wt = p.taper_b * p.b
            t = (ay - self.y_in) / wt
            s = 1 - t * t * (3 - 2 * t)
            ds = -6 * t * (1 - t) / wt * math.copysign(1.0, y)
        bk = p.b
        a1, a2, c1, c2 = y - bi - bk, y + bi - bk, y - bi + bk, y + bi + bk
        du_a = vt.U(a2) - vt.U(a1)
        du_c = vt.U(c2) - vt.U(c1)
        w0 = du_a - du_c
        m0 = (vt.V(a2) - vt.V(a1)) + (bk - y) * du_a - (vt.V(c2) - vt.V(c1)) + (bk + y) * du_c
        dw0 = vt.u(a2) - vt.u(a1) - vt.u(c2) + vt.u(c1)
        dm0 = bi * (vt.u(a1) + vt.u(a2) - vt.u(c1) - vt.u(c2)) - w0
        return (g * s * w0, g * s * m0, dg * s * w0, g * (s * dw0 + ds * w0),
                dg * s * m0, g * (s * dm0 + ds * m0))


@dataclass
class Source:
    x: float
    y: float
    theta: float
    speed: float
    wake: Wake


def fields(px: float, py: float, bi: float, sources: list[Source]):
    """W, M and their world gradients at (px, py)."""
    W = M = 0.0
    gw = [0.0, 0.0]
    gm = [0.0, 0.0]
    for s in sources:
        c, sn = math.cos(s.theta), math.sin(s.theta)
        rx, ry = px - s.x, py - s.y
        x, y = rx * c + ry * sn, -rx * sn + ry * c
        w, m, wx, wy, mx, my = s.wake.effect(bi, x, y)
        W += w
        M += m
        gw[0] += c * wx - sn * wy
        gw[1] += sn * wx + c * wy
        gm[0] += c * mx - sn * my
        gm[1] += sn * mx + c * my
    return W, M, gw, gm


def cost(px, py, bi, kappa, sources):
    """E = kappa |M| - W and its gradient."""
    W, M, gw, gm = fields(px, py, bi, sources)
    sg = float(M > 0) - float(M < 0)
    return kappa * abs(M) - W, [kappa * sg * gm[0] - gw[0], kappa * sg * gm[1] - gw[1]], W, M


def optimal_speed(p: Params, upwash_speed: float) -> float:
    """The positive root of v^4 + (L/2C1) wbar v - C2/C1 = 0 (Lemma 1)."""
    a = p.lift / (2 * p.c1) * upwash_speed
    c = p.c2 / p.c1
    hi = c ** 0.25 + abs(a) ** (1 / 3) + 1.0
    return brentq(lambda t: t ** 4 + a * t - c, 0.0, hi, xtol=1e-15, rtol=1e-15)


def seat_upwash(wake: Wake, b: float) -> float:
    """max over y of w(-mu, y), the most one wake of the agent's own kind gives."""
    r = minimize_scalar(lambda y: -wake.effect(b, -wake.p.mu, y)[0], bounds=(b, 4 * b),
                        method="bounded", options={"xatol": 1e-12})
    return -r.fun


def wrap(a: float) -> float:
    r = math.fmod(a, 2 * math.pi)
    if r < 0:
        r += 2 * math.pi
    return r - 2 * math.pi if r > math.pi else r


# --------------------------------------------------------------------------- controller


@dataclass
class Ctrl:
    epsilon: float
    theta_g: float
    rho: float
    seat_target: float | None
    horizon_s: float | None
    neighbour_speed: str

    @staticmethod
    def from_yaml(d: dict) -> "Ctrl":
        return Ctrl(d["epsilon"], d["theta_g"], d["rho"], d.get("seat_target"),
                    d.get("horizon_s"), d.get("neighbour_speed", "measured"))


def omega_band(theta, ctrl: Ctrl, omega_max, dt):
    off = wrap(theta - ctrl.theta_g)
    lo = max((-ctrl.epsilon - off) / dt, -omega_max)
    hi = min((ctrl.epsilon - off) / dt, omega_max)
    if lo <= hi:
        return lo, hi
    w = -omega_max if off > 0 else omega_max  # out of the band: turn back at full rate
    return w, w


class Solver:
    """Problem 1 (SLSQP), the violation check, Problem 2, for agents of one model."""

    VIOLATION_TOL = 1e-9  # m^2/s, times (1 + |E|): the same check as the Rust next_state

    def __init__(self, p: Params, ctrl: Ctrl, dt: float, jac: str = "analytic"):
        self.p, self.ctrl, self.dt, self.jac = p, ctrl, dt, jac
        self.wake = Wake(p)
        self.v_iso = (p.c2 / p.c1) ** 0.25
        self.w_seat = seat_upwash(self.wake, p.b)
        self.tau = max(ctrl.horizon_s or dt, dt)

    def step(self, own, others: list[Source]):
        """own = (x, y, theta, v); returns (v, omega, mode, E, W, M)."""
        p, ctrl, tau = self.p, self.ctrl, self.tau
        x, y, th, v_now = own
        e0, _, W, M = cost(x, y, p.b, p.kappa, others)
        v_star = optimal_speed(p, p.upwash_gain * W / (2 * p.b))
        rho = ctrl.rho
        if ctrl.seat_target is not None:
            f = ctrl.seat_target
            rho = ctrl.rho * min(1.0, (f * self.w_seat - W) / ((1 - f) * self.w_seat))
        if p.accel_max is None:
            v_lo, v_hi = p.v_min, p.v_max
        else:
            vc = min(max(v_now, p.v_min), p.v_max)
            v_lo = max(vc - p.accel_max * self.dt, p.v_min)
            v_hi = min(vc + p.accel_max * self.dt, p.v_max)
        w_lo, w_hi = omega_band(th, ctrl, p.omega_max, self.dt)
        ahead = [Source(s.x + math.cos(s.theta) * s.speed * tau,
                        s.y + math.sin(s.theta) * s.speed * tau, s.theta, s.speed, s.wake)
                 for s in others]
        sv, sw = 1.0 / (p.v_max - p.v_min), 1.0 / p.omega_max

        def objective(z):
            return ((z[0] - v_star) * sv) ** 2 + (z[1] * sw) ** 2

        def objective_jac(z):
            return [2 * (z[0] - v_star) * sv * sv, 2 * z[1] * sw * sw]

        def slack(z):  # >= 0 when admissible (SciPy's 'ineq' convention), m^2/s
            v, w = float(z[0]), float(z[1])
            tm = th + 0.5 * w * tau
            e1 = cost(x + v * tau * math.cos(tm), y + v * tau * math.sin(tm), p.b, p.kappa,
                      ahead)[0]
            return rho * tau - (e1 - e0)

        def slack_jac(z):
            v, w = float(z[0]), float(z[1])
            tm = th + 0.5 * w * tau
            d = (math.cos(tm), math.sin(tm))
            _, g, _, _ = cost(x + v * tau * d[0], y + v * tau * d[1], p.b, p.kappa, ahead)
            n = (-d[1], d[0])
            return [-tau * (g[0] * d[0] + g[1] * d[1]),
                    -v * tau * 0.5 * tau * (g[0] * n[0] + g[1] * n[1])]

        box = (min(max(v_star, v_lo), v_hi), min(max(0.0, w_lo), w_hi))
        cons = {"type": "ineq", "fun": slack}
        if self.jac == "analytic":
            cons["jac"] = slack_jac
        res = minimize(objective, box, jac=objective_jac if self.jac == "analytic" else None,
                       method="SLSQP", bounds=[(v_lo, v_hi), (w_lo, w_hi)],
                       constraints=[cons], options={"ftol": 1e-14, "maxiter": 100})
        v, w = float(res.x[0]), float(res.x[1])
        tol = self.VIOLATION_TOL * (1 + abs(e0))
        inside = v_lo - 1e-12 <= v <= v_hi + 1e-12 and w_lo - 1e-12 <= w <= w_hi + 1e-12
        if inside and slack((v, w)) >= -tol and math.isfinite(v) and math.isfinite(w):
            return min(max(v, v_lo), v_hi), min(max(w, w_lo), w_hi), "nominal", e0, W, M
        # The violation check failed: Problem 2, whose solution is the box optimum.
        return box[0], box[1], "relaxed", e0, W, M


# --------------------------------------------------------------------------- scenario


def apply_set(doc: dict, setting: str) -> None:
    key, _, value = setting.partition("=")
    node = doc
    parts = key.split(".")
    for k in parts[:-1]:
        node = node.setdefault(k, {})
    node[parts[-1]] = yaml.safe_load(value)


def start_states(doc: dict, p: Params, ctrl: Ctrl):
    """The line abreast without jitter (use --start for the Rust line's seeded jitter)."""
    line = doc["line_abreast"]
    n, sp = line["count"], line["spacing_m"]
    v0 = line.get("speed_mps") or (p.c2 / p.c1) ** 0.25
    s, c = math.sin(ctrl.theta_g), math.cos(ctrl.theta_g)
    half = (n - 1) / 2
    return [((k - half) * sp * -s, (k - half) * sp * c, ctrl.theta_g, v0) for k in range(n)]


def fly(doc: dict, duration: float, start=None, jac="analytic", out=None):
    """Flies the scenario; returns (rows, solve times per agent-step in s)."""
    p = Params.from_yaml(doc["params"])
    ctrl = Ctrl.from_yaml(doc["controller"])
    dt = doc["dt"]
    solver = Solver(p, ctrl, dt, jac)
    states = [tuple(a) for a in (start or start_states(doc, p, ctrl))]
    steps = int(round(duration / dt))
    rows, times = [], []
    for k in range(steps):
        t = k * dt
        sources = [Source(x, y, th, v if ctrl.neighbour_speed == "measured" else solver.v_iso,
                          solver.wake) for (x, y, th, v) in states]
        cmds = []
        for i, st in enumerate(states):
            others = sources[:i] + sources[i + 1:]
            t0 = time.perf_counter()
            cmd = solver.step(st, others)
            times.append(time.perf_counter() - t0)
            cmds.append(cmd)
        new = []
        for i, ((x, y, th, _), (v, w, mode, e, W, M)) in enumerate(zip(states, cmds)):
            rows.append((t, f"a{i}", x, y, th, v, w, W, M, e, mode))
            tm = th + 0.5 * w * dt
            new.append((x + v * dt * math.cos(tm), y + v * dt * math.sin(tm), wrap(th + w * dt), v))
        states = new
    for i, (x, y, th, v) in enumerate(states):
        rows.append((steps * dt, f"a{i}", x, y, th, v, float("nan"), float("nan"),
                     float("nan"), float("nan"), ""))
    if out:
        with open(out, "w", newline="") as f:
            wr = csv.writer(f)
            wr.writerow(["t", "agent", "x", "y", "theta", "v", "omega", "W", "M", "E", "mode"])
            wr.writerows(rows)
    return rows, times


# --------------------------------------------------------------------------- analysis


def analyse(rows) -> dict:
    """Line-abreast figures: along-track offsets behind the front (m), speeds (m/s)."""
    by_t: dict[float, dict[str, tuple]] = {}
    for r in rows:
        by_t.setdefault(round(float(r[0]), 6), {})[r[1]] = r
    ts = sorted(by_t)
    last = by_t[ts[-1]]
    agents = sorted(last, key=lambda a: float(last[a][3]))  # by lateral position y
    worst = 0.0
    for t in ts:
        xs = [float(r[2]) for r in by_t[t].values()]
        worst = max(worst, max(xs) - min(xs))
    front = max(float(last[a][2]) for a in agents)
    behind = {a: front - float(last[a][2]) for a in agents}
    # Speed over the last second, from positions (the commands jitter step to step).
    t1 = ts[-1]
    t0 = min(ts, key=lambda t: abs(t - (t1 - 1.0)))
    speed = {a: (float(last[a][2]) - float(by_t[t0][a][2])) / (t1 - t0) for a in agents}
    centre = agents[len(agents) // 2]
    edges = [agents[0], agents[-1]]
    return {
        "t_end_s": t1,
        "max_spread_m": worst,
        "behind_front_m": behind,
        "speed_last_1s_mps": speed,
        "mean_speed_last_1s_mps": sum(speed.values()) / len(speed),
        "centre_behind_edges_m": float(last[edges[0]][2] + last[edges[1]][2]) / 2
        - float(last[centre][2]) if len(agents) >= 3 else 0.0,
        "relaxed_share": sum(1 for r in rows if r[10] == "relaxed") / max(1, sum(1 for r in rows if r[10])),
    }


def read_csv(path):
    with open(path) as f:
        rd = csv.reader(f)
        head = next(rd)
        ix = [head.index(c) for c in ["t", "agent", "x", "y", "theta", "v", "omega", "W", "M", "E", "mode"]]
        return [tuple(float(r[i]) if k in (0, 2, 3, 4, 5) else r[i] for k, i in enumerate(ix)) for r in rd]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", nargs="?")
    ap.add_argument("--duration", type=float, help="s (default: the scenario's)")
    ap.add_argument("--out", help="trajectory CSV")
    ap.add_argument("--start", help="JSON start states (paper_step --initial)")
    ap.add_argument("--set", action="append", default=[], help="key=value override")
    ap.add_argument("--jac", choices=["analytic", "fd"], default="analytic",
                    help="constraint gradient: analytic, or SciPy's finite differences")
    ap.add_argument("--analyse", help="print the line-abreast figures of a trajectory CSV")
    a = ap.parse_args(argv)
    if a.analyse:
        print(json.dumps(analyse(read_csv(a.analyse)), indent=1))
        return 0
    if not a.scenario:
        ap.error("a scenario file is needed")
    with open(a.scenario) as f:
        doc = yaml.safe_load(f)
    for s in a.set:
        apply_set(doc, s)
    start = None
    if a.start:
        with open(a.start) as f:
            start = [(s["x"], s["y"], s["theta"], s["v"]) for s in json.load(f)["agents"]]
    duration = a.duration if a.duration is not None else doc["duration_s"]
    rows, times = fly(doc, duration, start, a.jac, a.out)
    times.sort()
    n = len(times)
    print(json.dumps({"analysis": analyse(rows)}, indent=1))
    print(f"agent-steps: {n}; solve time per agent-step (Problem 1 + check + Problem 2, no I/O): "
          f"mean {sum(times) / n:.6f} s, median {times[n // 2]:.6f} s, "
          f"p99 {times[min(n - 1, int(0.99 * n))]:.6f} s, max {times[-1]:.6f} s")
    # the line scripts/bench_offline.sh reads (the mean, as ours is a whole run over its steps)
    print(f"us_per_agent_step={1e6 * sum(times) / n:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
