"""Pose sources (`fleet.pose_source`) against real rclpy: motion capture's /poses
(motion_capture_tracking_interfaces/NamedPoseArray, built from msg/ by scripts/ros-env.sh),
the expected frame_id, and the bridge's pose-rate floor.

Needs: `cargo build --workspace --bins` and `. scripts/ros-env.sh`.
Run:   pytest -q tests/interop/test_mocap.py
Each test uses its own ROS_DOMAIN_ID (ANSEROIDS_TEST_DOMAIN_ID + offset, else random), every
wait is bounded, and every Rust process is killed at the end.

(a) rclpy plays motion_capture_tracking: /poses arrays (best effort, frame `world`) with
    cf1..cf5 and a rigid body that is no drone; the wake and controller nodes of
    config/fleet_mocap.yaml take cf1's and its neighbours' poses from them: cf1's
    controller commands, names the array's stamp as the pose it stepped on, and sees 4
    neighbours.
(b) the same arrays in frame `mocap`: the controller logs WRONG FRAME naming cf1 and the
    topic and commands nothing; back in `world`, it commands.
(c) the mock fleet in mocap mode publishes /poses at mock.pose_rate_hz (120 Hz) with every
    drone by name, frame `world`, stamped 5 ms (mock.latency_s) before it is sent.
(d) the bridge refuses to take off, naming the drones, when the poses are in the wrong
    frame (mock.pose_frame_id) or arrive below fleet.pose_rate_min_hz (the on-board
    estimate at 10 Hz); the mock is never told to take off.
"""

import math
import os
import random
import re
import subprocess
import time
from pathlib import Path

import pytest
from test_bridge import Proc, _binary  # the node processes and binaries, as test_bridge runs them

REPO = Path(__file__).resolve().parents[2]
FLEET = REPO / "config" / "fleet_mocap.yaml"
DRONES = ["cf1", "cf2", "cf3", "cf4", "cf5"]
START = {"cf1": (0.0, -1.0), "cf2": (0.01, -0.5), "cf3": (-0.01, 0.0), "cf4": (0.015, 0.5), "cf5": (-0.005, 1.0)}


def _domain(offset: int) -> int:
    raw = os.environ.get("ANSEROIDS_TEST_DOMAIN_ID")
    return int(raw) + 60 + offset if raw else random.randint(100, 200)


class Ros:
    """An rclpy node in its own context, spun on demand."""

    def __init__(self, domain, name):
        import rclpy

        self.rclpy = rclpy
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_for(self, seconds, every=None, period=0.02):
        """Spin `seconds`, calling `every()` each `period` s."""
        end = time.monotonic() + seconds
        next_call = 0.0
        while time.monotonic() < end:
            if every and time.monotonic() >= next_call:
                every()
                next_call = time.monotonic() + period
            self.executor.spin_once(timeout_sec=0.003)

    def spin_until(self, pred, timeout_s, every=None):
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            self.spin_for(0.05, every)
            if pred():
                return True
        return False

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.context)


def _sensor_qos():
    from rclpy.qos import qos_profile_sensor_data

    return qos_profile_sensor_data


class Mocap:
    """rclpy as motion_capture_tracking: every drone flies +x at 0.3 m/s at 0.5 m."""

    def __init__(self, ros, frame_id="world"):
        from motion_capture_tracking_interfaces.msg import NamedPoseArray

        self.ros, self.frame_id, self.t0 = ros, frame_id, time.monotonic()
        self.NamedPoseArray = NamedPoseArray
        self.pub = ros.node.create_publisher(NamedPoseArray, "/poses", _sensor_qos())
        self.stamps = []  # (sec, nanosec) of every array sent

    def publish(self):
        from motion_capture_tracking_interfaces.msg import NamedPose

        t = time.monotonic() - self.t0
        m = self.NamedPoseArray()
        m.header.frame_id = self.frame_id
        m.header.stamp = self.ros.node.get_clock().now().to_msg()
        for name, (x0, y0) in list(START.items()) + [("wand", (5.0, 5.0))]:
            p = NamedPose()
            p.name = name
            p.pose.position.x, p.pose.position.y, p.pose.position.z = x0 + 0.3 * t, y0, 0.5
            p.pose.orientation.w = 1.0
            m.poses.append(p)
        self.stamps.append((m.header.stamp.sec, m.header.stamp.nanosec))
        self.pub.publish(m)


@pytest.fixture()
def controller():
    """The wake and cf1's controller nodes of the mocap fleet, on a fresh domain."""
    domain = _domain(0)
    procs = [
        Proc([_binary("wake_sim_node"), "--fleet", FLEET, "--duration", "60"], domain),
        Proc([_binary("anseroid_node"), "--fleet", FLEET, "--id", "cf1", "--duration", "60"], domain),
    ]
    ros = Ros(domain, "mocap_probe")
    try:
        yield ros, procs
    finally:
        ros.close()
        for p in procs:
            p.close()


def test_poses_from_mocap_drive_the_controller(controller):
    from anseroids_msgs.msg import ControllerStatus
    from geometry_msgs.msg import Twist

    ros, (wake, ctrl) = controller
    twists, statuses = [], []
    ros.node.create_subscription(Twist, "/cf1/cmd_vel", twists.append, 10)
    ros.node.create_subscription(ControllerStatus, "/cf1/controller_status", statuses.append, 10)
    mocap = Mocap(ros)
    got = lambda: len(twists) >= 20 and any(s.neighbours == 4 for s in statuses)
    assert ros.spin_until(got, 30, mocap.publish), (
        f"twists={len(twists)} statuses={len(statuses)}\n{ctrl.log()[-3000:]}"
    )
    s = statuses[-1]
    assert s.agent_id == "cf1" and s.neighbours == 4, "cf2..cf5 from the array; `wand` is no drone"
    # the node keeps stamps as f64 s: equal to a few hundred ns
    used = s.pose_stamp.sec + 1e-9 * s.pose_stamp.nanosec
    assert min(abs(used - (a + 1e-9 * b)) for a, b in mocap.stamps) < 1e-6, "stepped on an array's stamp"
    assert all(math.isfinite(t.linear.x) and 0.0 < t.linear.x <= 2.0 for t in twists)
    log = "".join(ctrl.err)
    assert "subscribed" in log and "/poses" in log
    assert "WRONG FRAME" not in log
    for p in (wake, ctrl):
        assert p.p.poll() is None, p.log()[-2000:]


def test_a_pose_in_the_wrong_frame_is_named_and_commands_nothing(controller):
    from geometry_msgs.msg import Twist

    ros, (_, ctrl) = controller
    twists = []
    ros.node.create_subscription(Twist, "/cf1/cmd_vel", twists.append, 10)
    mocap = Mocap(ros, frame_id="mocap")
    named = lambda: any("WRONG FRAME" in l and "cf1" in l for l in ctrl.err)
    assert ros.spin_until(named, 30, mocap.publish), ctrl.log()[-3000:]
    ros.spin_for(2.0, mocap.publish)
    line = next(l for l in ctrl.err if "WRONG FRAME" in l and "cf1" in l)
    assert '"mocap"' in line and '"world"' in line and "/poses" in line, line
    assert not twists, f"{len(twists)} commands from poses in frame `mocap`"
    assert sum("WRONG FRAME" in l and "drone cf1" in l for l in ctrl.err) == 1, "logged once"
    # the same poses in the expected frame are flown by
    mocap.frame_id = "world"
    assert ros.spin_until(lambda: len(twists) >= 5, 20, mocap.publish), ctrl.log()[-3000:]


def test_the_mock_fleet_plays_mocap_at_its_rate_with_its_latency():
    from motion_capture_tracking_interfaces.msg import NamedPoseArray

    domain = _domain(1)
    ros = Ros(domain, "mocap_listener")
    arrays = []  # (receive wall time s, message)
    ros.node.create_subscription(
        NamedPoseArray, "/poses", lambda m: arrays.append((time.time(), m)), _sensor_qos()
    )
    mock = Proc([_binary("mock_fleet"), "--fleet", FLEET, "--duration", "30"], domain)
    try:
        assert ros.spin_until(lambda: len(arrays) >= 10, 20), mock.log()[-2000:]
        n0, t0 = len(arrays), time.monotonic()
        ros.spin_for(2.0)
        rate = (len(arrays) - n0) / (time.monotonic() - t0)
        assert 100.0 <= rate <= 130.0, f"{rate:.1f} arrays/s (mock.pose_rate_hz 120)"
        recv, last = arrays[-1]
        assert last.header.frame_id == "world"
        assert sorted(p.name for p in last.poses) == DRONES
        ages = [r - (m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec) for r, m in arrays[n0:]]
        ages.sort()
        median = ages[len(ages) // 2]
        print(f"mock /poses: {rate:.1f} Hz, stamp-to-receive median {median * 1e3:.1f} ms")
        assert 0.004 <= median < 0.05, f"median age {median * 1e3:.1f} ms (mock.latency_s 5 ms)"
    finally:
        mock.close()
        ros.close()


@pytest.mark.parametrize(
    "edit, named",
    [
        (("  seed: 1\n", "  seed: 1\n  pose_frame_id: mocap\n"), "WRONG FRAME"),
        (
            ("  pose_source: mocap ", "  pose_source: per_drone "),
            None,  # and 10 Hz below
        ),
    ],
    ids=["wrong_frame", "on_board_estimate_10hz"],
)
def test_the_bridge_refuses_to_take_off_on_poses_it_cannot_fly_by(tmp_path, edit, named):
    text = FLEET.read_text()
    assert edit[0] in text
    text = text.replace(*edit)
    if named is None:
        text = text.replace("  pose_rate_hz: 120 ", "  pose_rate_hz: 10 ")
        named = r"cf1 (9|10|11)\.\d Hz on /cf1/pose"
    path = tmp_path / "fleet.yaml"
    path.write_text(text)
    domain = _domain(2 if named == "WRONG FRAME" else 3)
    mock = Proc([_binary("mock_fleet"), "--fleet", path, "--duration", "40"], domain)
    bridge = Proc([_binary("fleet_bridge"), "--fleet", path, "--wait-services", "20"], domain)
    try:
        try:
            rc = bridge.p.wait(timeout=40)
        except subprocess.TimeoutExpired:
            pytest.fail(f"bridge still running\n{bridge.log()[-3000:]}")
        log = "".join(bridge.err)
        assert rc != 0, log[-3000:]
        assert "refusing to take off" in log and "pose_rate_min_hz" in log, log[-3000:]
        assert re.search(named, log), log[-3000:]
        assert not any(l.startswith("READY fleet_bridge") for l in bridge.out), "take-off ordered"
        assert "accepted=" not in "".join(mock.err), "the mock was told to take off"
        print(next(l for l in bridge.err if "refusing to take off" in l).strip()[-400:])
    finally:
        bridge.close()
        mock.close()
