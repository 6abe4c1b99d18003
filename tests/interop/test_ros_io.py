"""Interop of the Rust ROS layer (crates/ros_io, ros2-client/RustDDS) with real rclpy.

Needs: `cargo build -p ros_io --examples` (the `ros_echo` peer) and the env from
`. scripts/ros-env.sh` (rclpy + the built anseroids_msgs/crazyflie_interfaces packages).
Each run picks its own ROS_DOMAIN_ID (ANSEROIDS_TEST_DOMAIN_ID, else random in 100..200)
so parallel runs do not cross-talk. Every wait is bounded; the peer is always killed.
"""

import os
import random
import subprocess
import threading
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DISCOVERY_TIMEOUT_S = 20.0
ECHO_TIMEOUT_S = 20.0


def _echo_binary() -> Path:
    if os.environ.get("ROS_ECHO_BIN"):
        return Path(os.environ["ROS_ECHO_BIN"])
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return target / "debug" / "examples" / "ros_echo"


@pytest.fixture(scope="module")
def domain_id() -> int:
    raw = os.environ.get("ANSEROIDS_TEST_DOMAIN_ID")
    return int(raw) if raw else random.randint(100, 200)


@pytest.fixture(scope="module")
def echo(domain_id):
    binary = _echo_binary()
    if not binary.exists():
        pytest.fail(f"{binary} missing: run `cargo build -p ros_io --examples` first")
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), RUST_LOG="info")
    proc = subprocess.Popen(
        [str(binary), "--seconds", "120"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    lines: list[str] = []
    ready = threading.Event()

    def pump_stdout():
        for line in proc.stdout:
            lines.append(line)
            if line.startswith("READY"):
                ready.set()

    stderr_lines: list[str] = []

    def pump_stderr():
        for line in proc.stderr:
            stderr_lines.append(line)

    threading.Thread(target=pump_stdout, daemon=True).start()
    threading.Thread(target=pump_stderr, daemon=True).start()
    try:
        if not ready.wait(15.0):
            pytest.fail(f"ros_echo not ready; rc={proc.poll()} stderr={''.join(stderr_lines)[-2000:]}")
        assert f"domain={domain_id}" in lines[-1], lines
        proc.stdout_lines = lines
        yield proc
    finally:
        proc.kill()
        proc.wait(timeout=10)


@pytest.fixture(scope="module")
def rclpy_node(domain_id, echo):
    import rclpy

    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = rclpy.create_node("interop_probe", context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)


def _spin_until(executor, predicate, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
        if predicate():
            return True
    return False


def test_rclpy_sees_the_rust_node_topics_with_ros_type_names(rclpy_node):
    node, executor = rclpy_node
    want = {
        "/cf1/pose": "geometry_msgs/msg/PoseStamped",
        "/cf1/cmd_vel": "geometry_msgs/msg/Twist",
        "/cf1/wake": "anseroids_msgs/msg/WakeField",
    }
    seen: dict = {}

    def all_present():
        seen.clear()
        seen.update({name: types for name, types in node.get_topic_names_and_types()})
        return all(t in seen.get(name, []) for name, t in want.items())

    assert _spin_until(executor, all_present, DISCOVERY_TIMEOUT_S), f"graph: {seen}"
    for name, t in want.items():
        assert seen[name] == [t], f"{name} has types {seen[name]}"


def test_rclpy_sees_the_rust_node_by_name(rclpy_node):
    node, executor = rclpy_node
    found = []

    def present():
        found[:] = node.get_node_names_and_namespaces()
        return ("ros_echo", "/cf1") in found

    assert _spin_until(executor, present, DISCOVERY_TIMEOUT_S), f"nodes: {found}"


def test_pose_from_rclpy_is_echoed_as_twist_and_wakefield(rclpy_node):
    from anseroids_msgs.msg import WakeField
    from geometry_msgs.msg import PoseStamped, Twist

    node, executor = rclpy_node
    twists, wakes = [], []
    node.create_subscription(Twist, "/cf1/cmd_vel", twists.append, 10)
    node.create_subscription(WakeField, "/cf1/wake", wakes.append, 10)
    pub = node.create_publisher(PoseStamped, "/cf1/pose", 10)

    pose = PoseStamped()
    pose.header.frame_id = "world"
    pose.header.stamp.sec = 1234
    pose.header.stamp.nanosec = 5678
    pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = 1.5, -2.25, 0.75
    pose.pose.orientation.w = 1.0

    def echoed():
        pub.publish(pose)  # repeat: early samples can precede matching
        return any(t.linear.x == 1.5 for t in twists) and any(w.contributors > 0 for w in wakes)

    assert _spin_until(executor, echoed, ECHO_TIMEOUT_S), (
        f"twists={len(twists)} wakes={len(wakes)} pose subscribers={pub.get_subscription_count()}"
    )
    twist = next(t for t in twists if t.linear.x == 1.5)
    assert (twist.linear.y, twist.linear.z, twist.angular.z) == (-2.25, 0.75, 0.5)
    wake = next(w for w in wakes if w.contributors > 0)
    assert wake.agent_id == "cf1"
    assert (wake.w, wake.m, wake.e) == (1.5, -2.25, 0.75)
    assert (wake.header.stamp.sec, wake.header.stamp.nanosec) == (1234, 5678)
    assert wake.header.frame_id == "world"


def test_rust_takeoff_client_reaches_rclpy_server(rclpy_node, echo):
    from crazyflie_interfaces.srv import Takeoff

    node, executor = rclpy_node
    requests = []

    def handle(request, response):
        requests.append(request)
        return response

    node.create_service(Takeoff, "/cf1/takeoff", handle)
    # ros_echo starts calling takeoff after its first pose (sent by the test above, or now).
    from geometry_msgs.msg import PoseStamped

    pub = node.create_publisher(PoseStamped, "/cf1/pose", 10)
    pose = PoseStamped()
    pose.pose.position.z = 0.75

    def answered():
        pub.publish(pose)
        return requests and any(l.startswith("TAKEOFF_RESPONSE") for l in echo.stdout_lines)

    assert _spin_until(executor, answered, ECHO_TIMEOUT_S), f"requests={len(requests)}"
    req = requests[0]
    assert (req.group_mask, req.height) == (0, 0.75)
    assert (req.duration.sec, req.duration.nanosec) == (2, 500_000_000)


def test_rclpy_land_client_is_answered_by_rust_server(rclpy_node, echo):
    from crazyflie_interfaces.srv import Land

    node, executor = rclpy_node
    client = node.create_client(Land, "/cf1/land")
    assert _spin_until(executor, lambda: client.service_is_ready(), DISCOVERY_TIMEOUT_S)
    request = Land.Request(group_mask=0, height=0.125)
    request.duration.sec = 3
    future = client.call_async(request)
    assert _spin_until(executor, future.done, ECHO_TIMEOUT_S), "no response from Rust Land server"
    assert isinstance(future.result(), Land.Response)
    # The server logs the request after answering it: wait for the line, do not race it.
    assert _spin_until(
        executor,
        lambda: any(l.startswith("LAND_REQUEST height=0.125") for l in echo.stdout_lines),
        ECHO_TIMEOUT_S,
    ), echo.stdout_lines


def test_wakefield_schema_text_parses_with_rosbags_like_the_interface_package():
    from anseroids_msgs.msg import WakeField
    from rosbags.typesys import get_types_from_msg

    text = subprocess.run(
        [str(_echo_binary()), "--definition"], capture_output=True, text=True, timeout=30, check=True
    ).stdout
    types = get_types_from_msg(text, "anseroids_msgs/msg/WakeField")
    assert {"anseroids_msgs/msg/WakeField", "std_msgs/msg/Header", "builtin_interfaces/msg/Time",
            "geometry_msgs/msg/Vector3"} <= set(types)
    ours = [name for name, _ in types["anseroids_msgs/msg/WakeField"][1]]
    assert ours == list(WakeField.get_fields_and_field_types().keys())
