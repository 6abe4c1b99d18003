"""wake_sim_node + anseroid_node against real rclpy, as two processes and composed.

Needs: `cargo build -p anseroid_node -p wake_sim_node -p anseroids` and the env from
`. scripts/ros-env.sh`. Every test runs twice: the two nodes as their own processes, and both
in one `anseroids node composed` process (one DDS participant, the poses read once for both
through the process's pose view): the same topics, messages, discovery and NaN handling.
rclpy plays the fleet: PoseStamped for cf1..cf5 of config/fleet_testbed5.yaml, flying +x at
0.3 m/s from their initial positions; later cf6 (not in the fleet file: found by topic
discovery) flies ahead-right of cf1 where its wake gives cf1 upwash; then NaN poses.
Own ROS_DOMAIN_ID per run (ANSEROIDS_TEST_DOMAIN_ID, else random in 100..200); every wait
is bounded; both nodes are always killed.
"""

import math
import os
import random
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
FLEET = REPO / "config" / "fleet_testbed5.yaml"
TIMEOUT_S = 30.0
SPEED = 0.3  # m/s along lab +x
# fleet_testbed5.yaml initial positions (lab m)
START = {
    "cf1": (0.0, -1.0),
    "cf2": (0.01, -0.5),
    "cf3": (-0.01, 0.0),
    "cf4": (0.015, 0.5),
    "cf5": (-0.005, 1.0),
}
# mu = 0.4 m ahead of cf1 and 2b = 0.4 m to its right: cf1 sits in cf6's outboard upwash
CF6_START = (0.4, -1.4)


def _binary(name: str) -> Path:
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return target / "debug" / name


class Proc:
    def __init__(self, args, env):
        self.p = subprocess.Popen(
            args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env
        )
        self.err: list[str] = []
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self):
        for line in self.p.stderr:
            self.err.append(line)

    def tail(self) -> str:
        return "".join(self.err[-30:])


@pytest.fixture(scope="module")
def domain_id() -> int:
    raw = os.environ.get("ANSEROIDS_TEST_DOMAIN_ID")
    return int(raw) if raw else random.randint(100, 200)


# The nodes' log tags in a composed process (each node's lines carry its span's tag).
TAGS = {"wake_sim_node": "tag=wake_sim", "anseroid_node": "tag=cf1/anseroid"}


@pytest.fixture(scope="module", params=["per_node", "composed"])
def nodes(request, domain_id):
    composed = request.param == "composed"
    need = ("anseroids",) if composed else ("wake_sim_node", "anseroid_node")
    for b in need:
        if not _binary(b).exists():
            pytest.fail(
                f"{_binary(b)} missing: run `cargo build -p anseroid_node -p wake_sim_node -p anseroids`"
            )
    # the composed run on a domain of its own: the per-node run's nodes may still be leaving
    domain = domain_id + (1 if composed else 0)
    # plain text: the composed run's lines are told apart by their span's tag
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), RUST_LOG="info", NO_COLOR="1")
    if composed:
        host = Proc(
            [str(_binary("anseroids")), "node", "composed", "--fleet", str(FLEET),
             "--controllers", "cf1", "--wake", "--duration", "180"],
            env,
        )
        procs = {"wake_sim_node": host, "anseroid_node": host}
    else:
        wake = Proc([str(_binary("wake_sim_node")), "--fleet", str(FLEET), "--duration", "180"], env)
        ctrl = Proc(
            [str(_binary("anseroid_node")), "--fleet", str(FLEET), "--id", "cf1", "--duration", "180"],
            env,
        )
        procs = {"wake_sim_node": wake, "anseroid_node": ctrl}
    procs = Nodes(procs, domain, composed)
    try:
        yield procs
    finally:
        for pr in procs.values():
            if pr.p.poll() is None:
                pr.p.kill()
            pr.p.wait(timeout=10)


class Nodes(dict):
    """name -> Proc (composed: both names, one process), with the domain and the mode."""

    def __init__(self, procs, domain, composed):
        super().__init__(procs)
        self.domain = domain
        self.composed = composed

    def lines(self, name):
        """The log lines of node `name` (composed: the lines of its span)."""
        err = self[name].err
        return [l for l in err if TAGS[name] in l] if self.composed else err


class Fleet:
    """rclpy side: pose publishers and recorders."""

    def __init__(self, domain_id):
        import rclpy
        from anseroids_msgs.msg import ControllerStatus, WakeField
        from geometry_msgs.msg import PoseStamped, Twist

        self.rclpy = rclpy
        self.PoseStamped = PoseStamped
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("nodes_probe", context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.twists, self.wakes, self.statuses = [], [], []
        self.node.create_subscription(Twist, "/cf1/cmd_vel", self.twists.append, 10)
        self.node.create_subscription(WakeField, "/cf1/wake", self.wakes.append, 10)
        self.node.create_subscription(ControllerStatus, "/cf1/controller_status", self.statuses.append, 10)
        self.pubs = {}
        self.starts = {}
        for k, s in START.items():
            self.add(k, s)
        self.t0 = time.monotonic()
        self.nan_for: set[str] = set()
        self.sent = 0

    def add(self, name, start):
        self.pubs[name] = self.node.create_publisher(self.PoseStamped, f"/{name}/pose", 10)
        self.starts[name] = start

    def publish(self):
        t = time.monotonic() - self.t0
        stamp = self.node.get_clock().now().to_msg()
        self.sent += 1
        for name, pub in self.pubs.items():
            x0, y0 = self.starts[name]
            m = self.PoseStamped()
            m.header.frame_id = "world"
            m.header.stamp = stamp
            m.pose.position.x = x0 + SPEED * t
            m.pose.position.y = y0
            m.pose.position.z = 0.5
            m.pose.orientation.w = 1.0
            if name in self.nan_for and self.sent % 2 == 0:
                m.pose.position.x = math.nan
                m.pose.orientation.z = math.inf
            pub.publish(m)

    def run_until(self, predicate, timeout_s=TIMEOUT_S) -> bool:
        deadline = time.monotonic() + timeout_s
        next_pub = 0.0
        while time.monotonic() < deadline:
            if time.monotonic() >= next_pub:
                self.publish()
                next_pub = time.monotonic() + 0.02  # 50 Hz
            self.executor.spin_once(timeout_sec=0.005)
            if predicate():
                return True
        return False

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.context)


@pytest.fixture(scope="module")
def fleet(nodes):
    f = Fleet(nodes.domain)
    try:
        yield f
    finally:
        f.close()


def _alive(nodes):
    for name, pr in nodes.items():
        assert pr.p.poll() is None, f"{name} exited rc={pr.p.returncode}: {pr.tail()}"


def test_topics_have_ros_type_names(fleet, nodes):
    want = {
        "/cf1/cmd_vel": "geometry_msgs/msg/Twist",
        "/cf1/wake": "anseroids_msgs/msg/WakeField",
        "/cf1/controller_status": "anseroids_msgs/msg/ControllerStatus",
        "/cf5/wake": "anseroids_msgs/msg/WakeField",
    }
    seen: dict = {}

    def present():
        seen.clear()
        seen.update(dict(fleet.node.get_topic_names_and_types()))
        return all(t in seen.get(n, []) for n, t in want.items())

    assert fleet.run_until(present), f"graph: {seen}; wake log: {nodes['wake_sim_node'].tail()}"
    for n, t in want.items():
        assert seen[n] == [t], f"{n}: {seen[n]}"
    _alive(nodes)


def test_cf1_gets_finite_twists_wake_and_status(fleet, nodes):
    from anseroids_msgs.msg import ControllerStatus

    def got():
        # Until the first wake field arrives the controller steps on its own pose: wait for a
        # wake-triggered step too (a loaded machine can take a while to discover /cf1/wake).
        return (
            len(fleet.twists) >= 20
            and fleet.wakes
            and any(st.trigger == ControllerStatus.TRIGGER_WAKE for st in fleet.statuses)
        )

    assert fleet.run_until(got), (
        f"twists={len(fleet.twists)} wakes={len(fleet.wakes)} statuses={len(fleet.statuses)} "
        f"triggers={sorted({st.trigger for st in fleet.statuses})}\n"
        f"anseroid: {nodes['anseroid_node'].tail()}"
    )
    for tw in fleet.twists:
        assert math.isfinite(tw.linear.x) and math.isfinite(tw.angular.z)
        assert 0.0 < tw.linear.x <= 2.0, "within [v_min, v_max] of the fleet file"
    w = fleet.wakes[-1]
    assert w.agent_id == "cf1" and math.isfinite(w.w)
    s = fleet.statuses[-1]
    assert s.agent_id == "cf1" and s.neighbours == 4, s
    assert math.isfinite(s.v_cmd) and math.isfinite(s.solve_time_us) and s.solve_time_us >= 0
    # Latency fields: the stamp of a pose this test published for cf1, and in-node times.
    assert s.trigger in (
        ControllerStatus.TRIGGER_WAKE,
        ControllerStatus.TRIGGER_OWN_POSE,
        ControllerStatus.TRIGGER_DEADLINE,
    ), s.trigger
    assert s.pose_stamp.sec > 0, "the step names the own pose it used"
    for us in (s.pose_to_cmd_us, s.trigger_to_cmd_us):
        assert math.isfinite(us) and 0.0 <= us < 1e6, us
    assert any(
        st.trigger == ControllerStatus.TRIGGER_WAKE for st in fleet.statuses
    ), "with the wake node running, steps are triggered by wake fields"
    _alive(nodes)


def test_late_drone_is_discovered_and_gives_cf1_upwash(fleet, nodes):
    # let the five-drone state settle, then record the baseline
    fleet.run_until(lambda: False, timeout_s=1.0)
    base_w = fleet.wakes[-1].w
    base_n = fleet.wakes[-1].contributors
    fleet.add("cf6", CF6_START)

    def reflected():
        return (
            fleet.wakes
            and fleet.wakes[-1].contributors > base_n
            and fleet.statuses
            and fleet.statuses[-1].leader == "cf6"
            and fleet.statuses[-1].neighbours == 5
            # the controller may name cf6 (from poses) a tick before the wake topic has it
            and fleet.statuses[-1].w > base_w
        )

    assert fleet.run_until(reflected), (
        f"wake contributors {fleet.wakes[-1].contributors} (was {base_n}), "
        f"status leader={fleet.statuses[-1].leader!r} n={fleet.statuses[-1].neighbours} "
        f"w={fleet.statuses[-1].w} (was {base_w})\n"
        f"wake log: {nodes['wake_sim_node'].tail()}"
    )
    found = [l for l in nodes["anseroid_node"].err if "discovered a new pose topic" in l and "cf6" in l]
    if nodes.composed:
        # the process's pose view discovers cf6 once for both nodes
        assert len(found) == 1, found
        assert any("pose view: this process subscribes to the poses once" in l for l in nodes["anseroid_node"].err)
    else:
        for name in ("wake_sim_node", "anseroid_node"):
            assert any("discovered a new pose topic" in l and "cf6" in l for l in nodes[name].err), name
    assert fleet.wakes[-1].w > base_w, "cf6's upwash raises W at cf1"
    assert fleet.statuses[-1].w > base_w
    _alive(nodes)


def test_nan_poses_crash_nothing_and_never_reach_the_output(fleet, nodes):
    fleet.nan_for = {"cf1", "cf2"}
    n0 = len(fleet.twists)
    assert fleet.run_until(lambda: len(fleet.twists) >= n0 + 100), f"twists stopped at {len(fleet.twists)}"
    fleet.nan_for = set()
    _alive(nodes)
    for tw in fleet.twists[n0:]:
        assert math.isfinite(tw.linear.x) and math.isfinite(tw.angular.z), tw
    for w in fleet.wakes[-50:]:
        assert math.isfinite(w.w) and math.isfinite(w.dw_dt)
    assert any("non-finite pose dropped" in line for line in nodes.lines("anseroid_node"))
    assert any("non-finite pose dropped" in line for line in nodes.lines("wake_sim_node"))


def test_nodes_exit_cleanly_on_sigterm_within_a_second(fleet, nodes):
    # one process per node, or the one composed process once
    unique = {id(pr): (name, pr) for name, pr in nodes.items()}
    for name, pr in unique.values():
        t0 = time.monotonic()
        pr.p.send_signal(signal.SIGTERM)
        try:
            rc = pr.p.wait(timeout=3.0)
        except subprocess.TimeoutExpired:
            pytest.fail(f"{name} ignored SIGTERM")
        assert rc == 0, f"{name} rc={rc}: {pr.tail()}"
        assert time.monotonic() - t0 < 1.5, f"{name} took {time.monotonic() - t0:.2f} s"
