"""The suite's nodes as ROS 2 citizens, checked from real rclpy: `--ros-args` (`__ns`,
`__node`, `-r` remaps, `-p`, `--params-file`), fleet settings as ROS parameters through
rclpy's parameter client (the rcl_interfaces services `ros2 param list/get/set` use), and
logs on /rosout.

Needs: `cargo build -p wake_sim_node` and the env from `. scripts/ros-env.sh`. The node under
test is wake_sim_node (it needs no drones to start). Own ROS_DOMAIN_ID per run
(ANSEROIDS_TEST_DOMAIN_ID, else random in 100..200); every wait is bounded; the node is
always killed.
"""

import os
import random
import subprocess
import threading
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
FLEET = REPO / "config" / "fleet_testbed5.yaml"
TIMEOUT_S = 20.0


def _binary(name: str) -> Path:
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return target / "debug" / name


@pytest.fixture(scope="module")
def domain_id() -> int:
    raw = os.environ.get("ANSEROIDS_TEST_DOMAIN_ID")
    return int(raw) if raw else random.randint(100, 200)


@pytest.fixture(scope="module")
def probe(rclpy_probe):
    import rclpy
    from rcl_interfaces.msg import Log

    logs: list = []
    # /rosout as rqt_console reads it (rclpy's rosout QoS: reliable, transient local)
    qos = rclpy.qos.QoSProfile(
        depth=1000,
        reliability=rclpy.qos.ReliabilityPolicy.RELIABLE,
        durability=rclpy.qos.DurabilityPolicy.TRANSIENT_LOCAL,
    )
    rclpy_probe.create_subscription(Log, "/rosout", logs.append, qos)
    rclpy_probe.logs = logs
    return rclpy_probe


@pytest.fixture(scope="module")
def wake_node(domain_id, probe, tmp_path_factory):
    exe = _binary("wake_sim_node")
    if not exe.exists():
        pytest.fail(f"{exe} missing: run `cargo build -p wake_sim_node`")
    params = tmp_path_factory.mktemp("params") / "params.yaml"
    # as `ros2 launch` writes one: /** for every node, then one for this node by name
    params.write_text(
        "/**:\n  ros__parameters:\n    fleet:\n      pose_timeout_s: 0.7\n"
        "/lab/wake_probe:\n  ros__parameters:\n    controller.rho: -5.0\n"
    )
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), RUST_LOG="info")
    p = subprocess.Popen(
        [str(exe), "--fleet", str(FLEET), "--duration", "120", "--ros-args",
         "-r", "__node:=wake_probe", "-r", "__ns:=/lab", "--params-file", str(params),
         "-p", "lab.flight_height_m:=0.8", "-r", "/cf1/wake:=/lab/cf1/wake"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env,
    )
    err: list[str] = []
    threading.Thread(target=lambda: err.extend(p.stderr), daemon=True).start()
    p.err = err
    try:
        yield p
    finally:
        p.kill()
        p.wait(timeout=10)


def _spin_until(node, cond, timeout=TIMEOUT_S):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        node.ex.spin_once(timeout_sec=0.1)
        if cond():
            return True
    return False


def _call(node, request, tries=3):
    """Calls `request()` (a parameter client call) until it is answered. ros2-client's
    parameter servers reply at once, and a reply to a client whose reply reader their
    participant has not discovered yet is lost (rmw_fastrtps's servers wait for that match):
    a fresh client's first call can go unanswered. docs/ros.md says so."""
    for _ in range(tries):
        fut = request()
        node.ex.spin_until_future_complete(fut, timeout_sec=5.0)
        if fut.done():
            return fut.result()
    raise AssertionError(f"parameter service did not answer {tries} calls")


def test_ros_args_rename_the_node_and_remap_its_topics(probe, wake_node):
    found = _spin_until(probe, lambda: ("wake_probe", "/lab") in probe.get_node_names_and_namespaces())
    assert found, (probe.get_node_names_and_namespaces(), "".join(wake_node.err[-20:]))

    def topics():
        try:
            return dict(probe.get_publisher_names_and_types_by_node("wake_probe", "/lab"))
        except Exception:  # node info not complete yet
            return {}

    assert _spin_until(probe, lambda: "/lab/cf1/wake" in topics()), topics()
    t = topics()
    assert "/cf1/wake" not in t, "the remapped name replaces the original"
    assert "/cf2/wake" in t, "unremapped topics keep their names"


def test_fleet_settings_are_ros_parameters_with_overrides(probe, wake_node):
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(probe, "/lab/wake_probe")
    assert client.wait_for_services(timeout_sec=TIMEOUT_S), "".join(wake_node.err[-20:])
    # one section at a time (`ros2 param list NODE --param-prefixes lab`): the whole list is
    # over 1 KB, and RustDDS 0.15.1's fragmented service reply never reaches rclpy (docs/ros.md)
    names = []
    for section in ("fleet", "lab", "controller", "params", "robots"):
        names += _call(probe, lambda: client.list_parameters(prefixes=[section])).result.names
    for n in ("fleet.rate_hz", "lab.flight_height_m", "lab.arena.min", "controller.rho",
              "params.b", "robots.cf1.initial_position"):
        assert n in names, (n, sorted(names))
    assert all(n.split(".")[0] in ("fleet", "lab", "controller", "params", "robots") for n in names)
    assert "use_sim_time" in _call(probe, lambda: client.list_parameters(
        prefixes=["use_sim_time"])).result.names
    values = _call(probe, lambda: client.get_parameters(
        ["lab.flight_height_m", "fleet.pose_timeout_s", "controller.rho", "params.b",
         "robots.cf1.initial_position", "fleet.name"])).values
    assert values[0].double_value == pytest.approx(0.8), "-p overrides the fleet file"
    assert values[1].double_value == pytest.approx(0.7), "/** of the params file"
    assert values[2].double_value == pytest.approx(-5.0), "the node's own entry"
    assert values[3].double_value == pytest.approx(0.2), "from the fleet file"
    assert list(values[4].double_array_value) == pytest.approx([0.0, -1.0, 0.0])
    assert values[5].string_value == "testbed5"

    from rclpy.parameter import Parameter

    res = _call(probe, lambda: client.set_parameters(
        [Parameter("lab.flight_height_m", value=1.2)])).results
    assert not res[0].successful
    assert "restart the node" in res[0].reason


def test_logs_are_mirrored_to_rosout(probe, wake_node):
    def mine():
        return [m for m in probe.logs if m.name == "lab.wake_probe"]

    assert _spin_until(probe, lambda: any("ROS node started" in m.msg for m in mine())), (
        [(m.name, m.msg) for m in probe.logs][-10:], "".join(wake_node.err[-20:]))
    m = next(m for m in mine() if "ROS node started" in m.msg)
    assert m.level == 20  # INFO
    assert m.file.endswith(".rs") and m.line > 0


def test_bad_ros_arguments_are_named_and_refused(domain_id):
    exe = _binary("wake_sim_node")
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    r = subprocess.run([str(exe), "--fleet", str(FLEET), "--ros-args", "--frobnicate"],
                       capture_output=True, text=True, env=env, timeout=30)
    assert r.returncode == 2 and "--frobnicate" in r.stderr, r.stderr
    r = subprocess.run([str(exe), "--fleet", str(FLEET), "--duration", "1", "--ros-args", "-p",
                        "lab.flight_height_m:=-1"],
                       capture_output=True, text=True, env=env, timeout=30)
    assert r.returncode == 1, r.stderr
    assert "fleet_testbed5.yaml" in r.stderr and "lab.flight_height_m" in r.stderr, r.stderr
