"""TF both ways against real rclpy: with `fleet.pose_source: tf` the controller and the wake
node fly on `world → <id>` transforms an rclpy broadcaster sends on /tf (as crazyswarm2's
servers and its simulator do); the wake node broadcasts `world → model`, the frame its fields
are in; the mock fleet broadcasts `world → <id>` for every drone, matching its /<id>/pose.

Needs: `cargo build -p anseroid_node -p wake_sim_node -p mock_fleet` and the env from
`. scripts/ros-env.sh` (tf2_msgs is built there: the index has no wheel). Own ROS_DOMAIN_ID
per run; every wait is bounded; every node is always killed.
"""

import math
import os
import random
import subprocess
import threading
import time
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]
FLEET = REPO / "config" / "fleet_testbed5.yaml"
TIMEOUT_S = 30.0
SPEED = 0.3  # m/s along lab +x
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


@pytest.fixture(scope="module")
def ros(rclpy_probe):
    return rclpy_probe


def _spin_until(node, cond, timeout=TIMEOUT_S, each=None):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if each:
            each()
        node.ex.spin_once(timeout_sec=0.02)
        if cond():
            return True
    return False


def test_controllers_fly_on_tf_and_the_wake_node_broadcasts_the_model_frame(ros, domain_id, tmp_path):
    from geometry_msgs.msg import TransformStamped, Twist
    from tf2_msgs.msg import TFMessage

    for b in ("wake_sim_node", "anseroid_node"):
        assert _binary(b).exists(), f"{_binary(b)} missing: cargo build -p {b}"
    fleet = yaml.safe_load(FLEET.read_text())
    fleet["fleet"]["pose_source"] = "tf"
    fleet_file = tmp_path / "fleet_tf.yaml"
    fleet_file.write_text(yaml.safe_dump(fleet))
    twists, model = [], []

    def on_tf(m):
        model.extend(t for t in m.transforms if t.child_frame_id == "model")

    ros.create_subscription(Twist, "/cf1/cmd_vel", twists.append, 10)
    ros.create_subscription(TFMessage, "/tf", on_tf, 100)
    tf_pub = ros.create_publisher(TFMessage, "/tf", 100)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), RUST_LOG="info")
    procs = [
        Proc([str(_binary("wake_sim_node")), "--fleet", str(fleet_file), "--duration", "60"], env),
        Proc([str(_binary("anseroid_node")), "--fleet", str(fleet_file), "--id", "cf1",
              "--duration", "60"], env),
    ]
    t0 = time.monotonic()
    last = [0.0]

    def broadcast():  # world → cf1..cf5 at 50 Hz in one message, as tf2_ros sends a list
        now = time.monotonic()
        if now - last[0] < 0.02:
            return
        last[0] = now
        msg = TFMessage()
        stamp = ros.get_clock().now().to_msg()
        for name, (x0, y0) in START.items():
            t = TransformStamped()
            t.header.stamp = stamp
            t.header.frame_id = "world"
            t.child_frame_id = name
            t.transform.translation.x = x0 + SPEED * (now - t0)
            t.transform.translation.y = y0
            t.transform.translation.z = 0.5
            t.transform.rotation.w = 1.0
            msg.transforms.append(t)
        tf_pub.publish(msg)

    try:
        ok = _spin_until(ros, lambda: len(twists) >= 20 and len(model) >= 5, each=broadcast)
        assert ok, (len(twists), len(model), procs[0].tail(), procs[1].tail())
    finally:
        for p in procs:
            p.kill()
    assert all(math.isfinite(t.linear.x) and t.linear.x > 0 for t in twists), twists[-3:]
    m = model[-1]
    assert m.header.frame_id == "world"
    # testbed5's lab transform is the identity: the model frame sits at the lab origin
    assert abs(m.transform.translation.x) < 1e-6 and abs(m.transform.translation.y) < 1e-6
    assert m.transform.rotation.w == pytest.approx(1.0)


def test_the_mock_fleet_broadcasts_world_to_each_drone(ros, domain_id):
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import qos_profile_sensor_data
    from tf2_msgs.msg import TFMessage

    assert _binary("mock_fleet").exists(), "cargo build -p mock_fleet"
    frames, poses = {}, {}

    def on_tf(m):
        for t in m.transforms:
            frames[t.child_frame_id] = t

    ros.create_subscription(TFMessage, "/tf", on_tf, 100)
    ros.create_subscription(PoseStamped, "/cf3/pose", lambda m: poses.update(cf3=m),
                            qos_profile_sensor_data)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), RUST_LOG="info")
    mock = Proc([str(_binary("mock_fleet")), "--fleet", str(FLEET), "--duration", "60"], env)
    try:
        ok = _spin_until(ros, lambda: set(START) <= set(frames) and "cf3" in poses)
        assert ok, (sorted(frames), mock.tail())
    finally:
        mock.kill()
    for name, (x0, y0) in START.items():
        t = frames[name]
        assert t.header.frame_id == "world"
        assert t.transform.translation.x == pytest.approx(x0, abs=0.05)
        assert t.transform.translation.y == pytest.approx(y0, abs=0.05)
    p = poses["cf3"].pose.position
    assert frames["cf3"].transform.translation.y == pytest.approx(p.y, abs=0.05)
