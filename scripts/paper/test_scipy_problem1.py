"""The SciPy SLSQP implementation of the paper's Problem 1 (scipy_problem1.py) and the Rust
`controller.constraint: next_state` agree step by step: states along a SciPy flight from
testbed5's start are handed to the Rust controller (crates/sim/examples/paper_step.rs) and the
commands compared. Run by scripts/test.sh (pytest over scripts/paper)."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest
import yaml

import scipy_problem1 as sp

REPO = Path(__file__).resolve().parents[2]
SCENARIO = REPO / "config" / "testbed5.yaml"

# The paper's method at testbed5's parameters: rho = 0, one step, no speed-change bound, every
# wake in E and none of the one controller's additions (testbed5 flies the defaults; these
# name the paper's controller whole, as crates/paper/src/runs.rs PAPER_METHOD does).
PAPER = ["controller.epsilon=0.2", "controller.theta_g=0.0", "controller.rho=0",
         "controller.neighbour_speed=measured", "controller.seat_target=null",
         "controller.horizon_s=null", "controller.seat_seeking=null",
         "controller.heading_hold_s=null", "controller.separation=null",
         "params.accel_max=null"]
# The same with testbed5's speed-change bound (3 m/s^2): the reachable speeds narrow the box.
# (With rho < 0 over one step the demand can often be met only by turning, whose effect on
# E(p+) is O(dt^2): the optimum's turn rate is then ill-conditioned and the two solvers'
# turn rates differ; with testbed5's 1 s look-ahead the admissible set fragments across the
# turn rate. Neither is compared.)
SUITE = PAPER[:-1]


def paper_step() -> Path:
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    exe = target / "debug" / "examples" / "paper_step"
    if not exe.exists():
        subprocess.run(["cargo", "build", "-q", "-p", "sim", "--example", "paper_step"],
                       cwd=REPO, check=True)
    return exe


def rust(args: list[str], stdin: str = "") -> list[dict]:
    sets = [a for s in args for a in ("--set", s)]
    out = subprocess.run([str(paper_step()), str(SCENARIO), *sets, *(["--initial"] if not stdin else [])],
                         input=stdin, capture_output=True, text=True, check=True, timeout=60)
    return [json.loads(line) for line in out.stdout.splitlines() if line.strip()]


def doc_with(settings: list[str]) -> dict:
    doc = yaml.safe_load(SCENARIO.read_text())
    for s in settings + ["controller.constraint=next_state"]:
        sp.apply_set(doc, s)
    return doc


@pytest.mark.parametrize("settings", [PAPER, SUITE], ids=["paper_rho0", "paper_rho0_accel_max"])
def test_scipy_and_rust_next_state_commands_agree_on_recorded_states(settings):
    start = [(a["x"], a["y"], a["theta"], a["v"])
             for a in rust(settings + ["controller.constraint=next_state"])[0]["agents"]]
    doc = doc_with(settings)
    rows, _ = sp.fly(doc, 1.0, start)
    n = len(start)
    steps = len(rows) // n - 1  # the last block is the final state, without commands
    picked = list(range(0, steps, 5))
    lines = []
    for k in picked:
        block = rows[k * n:(k + 1) * n]
        lines.append(json.dumps({"agents": [{"x": r[2], "y": r[3], "theta": r[4], "v": r[5]}
                                            for r in block]}))
    # The state's v is the previous command; the step's neighbour speeds are those states' v.
    answers = rust(settings + ["controller.constraint=next_state"], "\n".join(lines) + "\n")
    assert len(answers) == len(picked)
    worst_v = worst_w = 0.0
    binding = 0
    for k, ans in zip(picked, answers):
        block = rows[k * n:(k + 1) * n]
        for r, c in zip(block, ans["commands"]):
            assert r[10] == c["mode"], (k, r, c)
            worst_v = max(worst_v, abs(c["v"] - next_v(rows, k, n, r[1])))
            worst_w = max(worst_w, abs(c["omega"] - r[6]))
            binding += c["binding"]
    assert binding >= 5, f"the constraint bound in only {binding} compared commands"
    # SLSQP resolves the turn rate, whose weight in the objective is tiny here, to ~1e-6.
    assert worst_v < 1e-5 and worst_w < 1e-5, (worst_v, worst_w)


def next_v(rows, k, n, agent):
    """The speed SciPy commanded at step k: the v of the agent's state at step k + 1."""
    for r in rows[(k + 1) * n:(k + 2) * n]:
        if r[1] == agent:
            return r[5]
    raise KeyError(agent)
