"""Sim time against real rclpy: an rclpy node publishes /clock at 0.2x real time (from sim
100 s) and the drones' poses stamped in that time; the wake node and a controller started with
`--ros-args -p use_sim_time:=true` stamp their outputs in sim time and do not take the poses
for stale (on the system clock the poses would be ~1.7e9 s old and dropped: no command).

Needs: `cargo build -p anseroid_node -p wake_sim_node` and the env from `. scripts/ros-env.sh`.
Own ROS_DOMAIN_ID per run; every wait is bounded; every node is always killed.
"""

import math
import os
import random
import subprocess
import threading
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
FLEET = REPO / "config" / "fleet_testbed5.yaml"
TIMEOUT_S = 40.0
RATE = 0.2  # sim s per real s
SIM_T0 = 100.0
SPEED = 0.3  # m/s along lab +x, in sim time
START = {"cf1": (0.0, -1.0), "cf2": (0.01, -0.5), "cf3": (-0.01, 0.0), "cf4": (0.015, 0.5),
         "cf5": (-0.005, 1.0)}


def _binary(name: str) -> Path:
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return target / "debug" / name


class Proc:
    def __init__(self, args, env):
        self.p = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                  text=True, env=env)
        self.err: list[str] = []
        threading.Thread(target=lambda: self.err.extend(self.p.stderr), daemon=True).start()

    def tail(self) -> str:
        return "".join(self.err[-20:])

    def kill(self):
        if self.p.poll() is None:
            self.p.kill()
        self.p.wait(timeout=10)


@pytest.fixture(scope="module")
def domain_id() -> int:
    raw = os.environ.get("ANSEROIDS_TEST_DOMAIN_ID")
    return int(raw) if raw else random.randint(100, 200)


def _secs(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def test_nodes_on_use_sim_time_stamp_in_clock_time_and_fly_on_sim_stamped_poses(
        rclpy_probe, domain_id):
    from anseroids_msgs.msg import ControllerStatus, WakeField
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import PoseStamped, Twist
    from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
    from rosgraph_msgs.msg import Clock

    ros = rclpy_probe
    for b in ("wake_sim_node", "anseroid_node"):
        assert _binary(b).exists(), f"{_binary(b)} missing: cargo build -p {b}"
    twists, status, wakes = [], [], []
    ros.create_subscription(Twist, "/cf1/cmd_vel", twists.append, 10)
    ros.create_subscription(ControllerStatus, "/cf1/controller_status", status.append, 10)
    ros.create_subscription(WakeField, "/cf1/wake", wakes.append, 10)
    clock_qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                           history=HistoryPolicy.KEEP_LAST)
    clock_pub = ros.create_publisher(Clock, "/clock", clock_qos)
    pose_pubs = {n: ros.create_publisher(PoseStamped, f"/{n}/pose", 10) for n in START}
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), RUST_LOG="info")
    sim = ["--ros-args", "-p", "use_sim_time:=true"]
    procs = [
        Proc([str(_binary("wake_sim_node")), "--fleet", str(FLEET), "--duration", "30"] + sim,
             env),
        Proc([str(_binary("anseroid_node")), "--fleet", str(FLEET), "--id", "cf1",
              "--duration", "30"] + sim, env),
    ]
    t0 = time.monotonic()
    last = [0.0]

    def sim_now() -> float:
        return SIM_T0 + RATE * (time.monotonic() - t0)

    def publish():  # /clock and the poses at 100 Hz real (20 Hz... in sim: 0.002 s apart x5)
        now = time.monotonic()
        if now - last[0] < 0.01:
            return
        last[0] = now
        t = sim_now()
        stamp = Time(sec=int(t), nanosec=int((t - int(t)) * 1e9))
        clock_pub.publish(Clock(clock=stamp))
        for name, (x0, y0) in START.items():
            m = PoseStamped()
            m.header.stamp = stamp
            m.header.frame_id = "world"
            m.pose.position.x = x0 + SPEED * (t - SIM_T0)
            m.pose.position.y = y0
            m.pose.position.z = 0.5
            m.pose.orientation.w = 1.0
            pose_pubs[name].publish(m)

    try:
        deadline = time.monotonic() + TIMEOUT_S
        while time.monotonic() < deadline and not (len(twists) >= 20 and len(status) >= 20
                                                    and len(wakes) >= 20):
            publish()
            ros.ex.spin_once(timeout_sec=0.005)
        assert len(twists) >= 20 and len(status) >= 20 and len(wakes) >= 20, (
            len(twists), len(status), len(wakes), procs[0].tail(), procs[1].tail())
        end = sim_now()
    finally:
        for p in procs:
            p.kill()
    # commands from fresh poses: forward along +x, finite
    assert all(math.isfinite(t.linear.x) for t in twists), twists[-3:]
    assert sum(t.linear.x > 0 for t in twists[-10:]) >= 8, [t.linear.x for t in twists[-10:]]
    # stamped in sim time: between the sim start and now in sim time, nowhere near wall time
    for m in status[-10:] + wakes[-10:]:
        s = _secs(m.header.stamp)
        assert SIM_T0 <= s <= end + 0.05, (s, SIM_T0, end)
    # and moving with it: the newest stamps are within a sim second of the clock
    assert end - _secs(status[-1].header.stamp) < 1.0
