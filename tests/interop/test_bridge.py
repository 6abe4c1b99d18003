"""Interop of the fleet_bridge and mock_fleet nodes (Rust, ros2-client) with real rclpy.

Needs: `cargo build -p fleet_bridge --bins` and `. scripts/ros-env.sh`.
Run:   pytest -q tests/interop/test_bridge.py
Each test uses its own ROS_DOMAIN_ID (ANSEROIDS_TEST_DOMAIN_ID + offset, else random), every
wait is bounded, and the Rust process is always killed.

(a) rclpy plays the crazyswarm2 server for fleet_bridge (backend `crazyswarm2`): take-off for
    every drone, VelocityWorld for cf1 = (0.4 cos ψ, 0.4 sin ψ) with yaw_rate = +degrees(0.5)
    (crazyswarm2 cflib convention, CCW positive); /<id>/status (crazyflie_interfaces/Status)
    at 2 Hz with cf2's battery_voltage dropping to 3.0 V (< critical 3.2 V) once formation
    flight runs → cf2 gets notify_setpoints_stop then land and no more VelocityWorld while cf1
    keeps streaming with no gap over 300 ms on arrival (100 ms by the bridge's stamps); on
    SIGINT notify_setpoints_stop before land, exit 0.
(b) mock_fleet alone: take-off → pose rises to the height; VelocityWorld → pose moves; no
    setpoint for > 0.5 s → pose holds.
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
DRONES = ["cf1", "cf2", "cf3", "cf4", "cf5"]
YAW = 0.3  # rad, pose yaw of cf1 published by the test
V, OMEGA = 0.4, 0.5  # m/s, rad/s on /cf1/cmd_vel


def _binary(name: str) -> Path:
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    path = target / "debug" / name
    if not path.exists():
        pytest.fail(f"{path} missing: run `cargo build -p fleet_bridge --bins` first")
    return path


def _domain(offset: int) -> int:
    raw = os.environ.get("ANSEROIDS_TEST_DOMAIN_ID")
    return int(raw) + offset if raw else random.randint(100, 200)


class Proc:
    """A Rust node with its stdout/stderr pumped into lists; killed on close."""

    def __init__(self, args, domain):
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), RUST_LOG="info")
        self.p = subprocess.Popen(
            [str(a) for a in args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
        )
        self.out, self.err = [], []
        self.ready = threading.Event()
        threading.Thread(target=self._pump, args=(self.p.stdout, self.out, True), daemon=True).start()
        threading.Thread(target=self._pump, args=(self.p.stderr, self.err, False), daemon=True).start()

    def _pump(self, stream, sink, is_stdout):
        for line in stream:
            sink.append(line)
            if is_stdout and line.startswith("READY"):
                self.ready.set()

    def log(self) -> str:
        return "".join(self.err)[-4000:]

    def close(self):
        if self.p.poll() is None:
            self.p.kill()
        self.p.wait(timeout=10)


class Ros:
    """rclpy node spun by a background executor thread."""

    def __init__(self, domain, name):
        import rclpy
        from rclpy.executors import MultiThreadedExecutor

        self.rclpy = rclpy
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = MultiThreadedExecutor(num_threads=2, context=self.context)
        self.executor.add_node(self.node)
        self.extra = []
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        try:
            self.executor.spin()
        except Exception:  # shutdown races are not test failures
            pass

    def dedicated_node(self, name):
        """A second node with its own single-threaded executor and thread, for a stream that must
        not share an executor (and its queueing delays) with everything else."""
        from rclpy.executors import SingleThreadedExecutor

        node = self.rclpy.create_node(name, context=self.context)
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(node)
        self.extra.append((node, executor))
        threading.Thread(target=self._spin_other, args=(executor,), daemon=True).start()
        return node

    @staticmethod
    def _spin_other(executor):
        try:
            executor.spin()
        except Exception:  # shutdown races are not test failures
            pass

    def close(self):
        for node, executor in self.extra:
            executor.shutdown(timeout_sec=2.0)
            node.destroy_node()
        self.executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.context)


def _wait(pred, timeout_s, step=0.05) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(step)
    return False


def _cadence_log(line: str):
    """Print a measurement (pytest -s) and append it to $ANSEROIDS_CADENCE_LOG if set."""
    print(line)
    if os.environ.get("ANSEROIDS_CADENCE_LOG"):
        with open(os.environ["ANSEROIDS_CADENCE_LOG"], "a") as f:
            f.write(line + "\n")


def _pose_msg(x, y, z, yaw):
    from geometry_msgs.msg import PoseStamped

    m = PoseStamped()
    m.header.frame_id = "world"
    m.pose.position.x, m.pose.position.y, m.pose.position.z = float(x), float(y), float(z)
    m.pose.orientation.z = math.sin(yaw / 2.0)
    m.pose.orientation.w = math.cos(yaw / 2.0)
    return m


@pytest.fixture()
def crazyswarm2_fleet(tmp_path):
    text = FLEET.read_text()
    assert "backend: mock" in text and "setpoint: full_state" in text
    path = tmp_path / "fleet_cs2.yaml"
    # these tests read the velocity-world stream (full state: test_crazyswarm2_lab.py)
    text = text.replace("backend: mock", "backend: crazyswarm2")
    path.write_text(text.replace("setpoint: full_state", "setpoint: velocity_world"))
    return path


def test_bridge_against_rclpy_crazyswarm2_server(crazyswarm2_fleet):
    from crazyflie_interfaces.msg import Status, VelocityWorld
    from crazyflie_interfaces.srv import Land, NotifySetpointsStop, Takeoff
    from geometry_msgs.msg import PoseStamped, Twist
    from std_srvs.srv import Empty

    domain = _domain(0)
    ros = Ros(domain, "fake_crazyswarm2")
    calls = []  # (monotonic time, drone, service, request)
    vel = {d: [] for d in DRONES}
    lock = threading.Lock()
    node = ros.node
    streams = ros.dedicated_node("fake_crazyswarm2_streams")

    def handler(drone, service):
        def h(request, response):
            with lock:
                calls.append((time.monotonic(), drone, service, request))
            return response

        return h

    arrivals = {d: [] for d in DRONES}  # (monotonic arrival time, bridge stamp s)

    def on_vel(drone):
        def cb(m):
            arrivals[drone].append((time.monotonic(), m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec))
            vel[drone].append(m)

        return cb

    pubs = {}
    for d in DRONES:
        node.create_service(Takeoff, f"/{d}/takeoff", handler(d, "takeoff"))
        node.create_service(Land, f"/{d}/land", handler(d, "land"))
        node.create_service(NotifySetpointsStop, f"/{d}/notify_setpoints_stop", handler(d, "notify_setpoints_stop"))
        node.create_service(Empty, f"/{d}/emergency", handler(d, "emergency"))
        # cf1's and cf2's streams are judged by their cadence: their own executor thread and a
        # history of 5 s, so a busy executor neither delays nor (KEEP_LAST) drops their samples.
        judged = d in ("cf1", "cf2")
        (streams if judged else node).create_subscription(
            VelocityWorld, f"/{d}/cmd_velocity_world", on_vel(d), 500 if judged else 10
        )
        pubs[d] = node.create_publisher(PoseStamped, f"/{d}/pose", 10)
    # the moving model frame (the shipped fleet files fly lab.frame: moving), latched
    from anseroids_msgs.msg import ModelFrame
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    frames = []
    latched = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    streams.create_subscription(ModelFrame, "/anseroids/model_frame", frames.append, latched)
    cmd = node.create_publisher(Twist, "/cf1/cmd_vel", 10)
    cmd2 = node.create_publisher(Twist, "/cf2/cmd_vel", 10)  # cf2 flies too (no watchdog land)
    status_pubs = {d: node.create_publisher(Status, f"/{d}/status", 10) for d in DRONES}
    low = {"cf2": False}  # set once formation flight is seen

    def publish_status():
        for d in DRONES:
            m = Status()
            m.battery_voltage = 3.0 if low.get(d) else 4.0
            m.pm_state = Status.PM_STATE_LOW_POWER if low.get(d) else Status.PM_STATE_BATTERY
            status_pubs[d].publish(m)

    node.create_timer(0.5, publish_status)

    def publish():
        for i, d in enumerate(DRONES):
            pubs[d].publish(_pose_msg(0.0, -1.0 + 0.5 * i, 0.5, YAW if d == "cf1" else 0.0))
        t = Twist()
        t.linear.x, t.angular.z = V, OMEGA
        cmd.publish(t)
        cmd2.publish(t)

    # Poses and commands from their own thread, not an executor timer: the executor is busy with
    # 100 Hz VelocityWorld callbacks of five drones and would starve a timer, and a command gap
    # over 250 ms makes the bridge's watchdog hover the drone.
    stop_pub = threading.Event()

    def pump_commands():
        while not stop_pub.is_set():
            publish()
            time.sleep(0.02)

    threading.Thread(target=pump_commands, daemon=True).start()
    bridge = Proc([_binary("fleet_bridge"), "--fleet", crazyswarm2_fleet, "--wait-services", "20"], domain)
    try:
        assert bridge.ready.wait(40), f"bridge not ready; rc={bridge.p.poll()} log:\n{bridge.log()}"
        took_off = lambda: {c[1] for c in calls if c[2] == "takeoff"} == set(DRONES)
        assert _wait(took_off, 15), f"takeoff calls: {[c[1:3] for c in calls]}\n{bridge.log()}"
        for c in calls:
            if c[2] == "takeoff":
                assert abs(c[3].height - 0.5) < 1e-6, "flight height from lab.flight_height_m"

        # take-off 2 s + settle 0.5 s, then formation: cf1 streams VelocityWorld
        assert _wait(lambda: len(vel["cf1"]) >= 20, 15), f"no VelocityWorld for cf1\n{bridge.log()}"
        m = vel["cf1"][-1]
        # lab velocity = the model command along the drone's yaw, less the frame's v_ref along
        # θ_g = 0 (which the bridge published through our interface package to rclpy)
        assert frames, f"no /anseroids/model_frame\n{bridge.log()}"
        f = frames[-1]
        assert f.moving and f.header.frame_id == "world" and f.theta_g == 0.0, f
        assert 0.3 < f.v_ref < 0.5, f"v_ref starts at v*0 = 0.42 m/s: {f}"
        assert abs(m.vel.x - (V * math.cos(YAW) - f.v_ref)) < 5e-3, (m, f)
        assert abs(m.vel.y - V * math.sin(YAW)) < 1e-3, m
        assert abs(m.vel.z) < 1e-3, "at flight height: no climb"
        # crazyswarm2 cflib convention: deg/s, CCW positive
        assert abs(m.yaw_rate - math.degrees(OMEGA)) < 1e-2, m.yaw_rate

        # Low battery on cf2's /status: cf2 lands (notify first) and drops out, cf1 flies on.
        assert _wait(lambda: len(vel["cf2"]) >= 20, 15), f"no VelocityWorld for cf2\n{bridge.log()}"
        t_low = time.monotonic()
        low["cf2"] = True
        cf2_landed = lambda: any(c[1] == "cf2" and c[2] == "land" for c in calls)
        assert _wait(cf2_landed, 10), f"cf2 never landed on low battery\n{bridge.log()}"
        t_land_wall = time.time()
        with lock:
            cf2_seq = [(c[0], c[2]) for c in calls if c[1] == "cf2"]
        t_land = next(t for t, s in cf2_seq if s == "land")
        names = [s for _, s in cf2_seq]
        assert "notify_setpoints_stop" in names[: names.index("land")], names
        assert t_land - t_low >= 0.9, f"debounced (1 s): landed {t_land - t_low:.2f} s after low"
        assert not any(c[1] == "cf1" and c[2] == "land" for c in calls), "cf1 must not land"
        assert "battery critical" in "".join(bridge.err), "landed for the battery, not a watchdog"
        # Let setpoints already in flight (reliable, queued in callbacks) arrive first.
        time.sleep(0.5)
        n_cf1, n_cf2 = len(vel["cf1"]), len(vel["cf2"])
        time.sleep(2.0)
        assert len(vel["cf1"]) - n_cf1 >= 100, "cf1 keeps receiving VelocityWorld"
        # cf1's cadence while cf2 lands: from the low-battery reading to 2.5 s after cf2's land
        # call (a Crazyflie levels off after 500 ms without setpoints). Arrival gaps include this
        # harness's scheduling; gaps of the bridge's stamps show what it sent (history 500, so
        # none are dropped here). With cf1's stream on the shared executor and depth 10, gaps of
        # 140-590 ms were seen here, all the harness's: the bridge's own loop never ran late
        # (its exit log) and fleet_bridge/tests/bridge_loop.rs pins the loop's cadence. On its
        # own executor both gaps stayed <= 16 ms over 5 runs; the bounds leave room for load.
        window = [a for a in list(arrivals["cf1"]) if t_low <= a[0] <= t_land + 2.5]
        assert len(window) >= 100, f"only {len(window)} cf1 setpoints while cf2 landed"
        arrival_gap = max(b[0] - a[0] for a, b in zip(window, window[1:]))
        stamp_gap = max(b[1] - a[1] for a, b in zip(window, window[1:]))
        _cadence_log(
            f"cf1 during cf2's landing: {len(window)} setpoints, largest arrival gap "
            f"{arrival_gap * 1e3:.0f} ms, largest stamp gap {stamp_gap * 1e3:.0f} ms"
        )
        assert stamp_gap < 0.1, f"the bridge paused cf1's setpoints for {stamp_gap * 1e3:.0f} ms"
        assert arrival_gap < 0.3, f"cf1 got no setpoint for {arrival_gap * 1e3:.0f} ms"
        # Judge by the bridge's stamps: a reliable reader may still get old samples repaired late.
        stamp = lambda m: m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
        late = [m for m in vel["cf2"][n_cf2 - 50 if n_cf2 > 50 else 0:] if stamp(m) > t_land_wall + 0.1]
        assert len(late) <= 2, f"cf2 dropped out, yet {len(late)} VelocityWorld stamped after its landing"

        n_before = len(calls)
        bridge.p.send_signal(signal.SIGINT)
        try:
            rc = bridge.p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            pytest.fail(f"bridge did not exit after SIGINT\n{bridge.log()}")
        assert rc == 0, f"rc={rc}\n{bridge.log()}"
        timing = [l for l in bridge.err if "loop timing" in l]
        assert timing, f"the bridge logs its loop timing when it ends\n{bridge.log()}"
        _cadence_log(timing[-1].strip())

        with lock:
            seq = [(c[1], c[2]) for c in calls]
        cf1 = [s for d, s in seq if d == "cf1"]
        assert "land" in cf1, f"cf1 never landed: {cf1}"
        assert "notify_setpoints_stop" in cf1
        assert cf1.index("notify_setpoints_stop") < cf1.index("land"), cf1
        assert any(d == "cf1" and s == "land" for d, s in seq[n_before:]), "cf1 landed on SIGINT"
        for d in DRONES:
            mine = [s for dd, s in seq if dd == d]
            if "land" in mine:
                assert "notify_setpoints_stop" in mine[: mine.index("land")], f"{d}: {mine}"
            assert "emergency" not in mine
    finally:
        stop_pub.set()
        bridge.close()
        ros.close()


def test_a_server_without_cmd_velocity_world_keeps_that_drone_on_the_ground_and_names_the_topic(crazyswarm2_fleet):
    """crazyswarm2's sim backend (and servers before 1.0.4) offer the services but never
    subscribe to cmd_velocity_world: the drone would take off and never move."""
    from crazyflie_interfaces.msg import VelocityWorld
    from crazyflie_interfaces.srv import Land, NotifySetpointsStop, Takeoff
    from geometry_msgs.msg import PoseStamped
    from std_srvs.srv import Empty

    domain = _domain(2)
    ros = Ros(domain, "fake_crazyswarm2_no_setpoints")
    node = ros.node
    takeoffs = []

    def on_takeoff(drone):
        def h(request, response):
            takeoffs.append(drone)
            return response

        return h

    pubs = {}
    for d in DRONES:
        node.create_service(Takeoff, f"/{d}/takeoff", on_takeoff(d))
        node.create_service(Land, f"/{d}/land", lambda req, resp: resp)
        node.create_service(NotifySetpointsStop, f"/{d}/notify_setpoints_stop", lambda req, resp: resp)
        node.create_service(Empty, f"/{d}/emergency", lambda req, resp: resp)
        if d != "cf3":  # cf3's server has no setpoint subscriber
            node.create_subscription(VelocityWorld, f"/{d}/cmd_velocity_world", lambda m: None, 10)
        pubs[d] = node.create_publisher(PoseStamped, f"/{d}/pose", 10)
    stop = threading.Event()

    def pump():
        while not stop.is_set():
            for i, d in enumerate(DRONES):
                pubs[d].publish(_pose_msg(0.0, -1.0 + 0.5 * i, 0.0, 0.0))
            time.sleep(0.02)  # 50 Hz: above the bridge's pose-rate floor (fleet.pose_rate_min_hz)

    threading.Thread(target=pump, daemon=True).start()
    bridge = Proc([_binary("fleet_bridge"), "--fleet", crazyswarm2_fleet, "--wait-services", "6"], domain)
    try:
        assert bridge.ready.wait(40), f"bridge not ready; rc={bridge.p.poll()} log:\n{bridge.log()}"
        assert _wait(lambda: {"cf1", "cf2", "cf4", "cf5"} <= set(takeoffs), 15), f"{takeoffs}\n{bridge.log()}"
        time.sleep(1.0)
        assert "cf3" not in takeoffs, "a drone whose setpoints nobody reads must stay on the ground"
        log = "".join(bridge.err)
        assert "/cf3/cmd_velocity_world has no subscriber" in log, log[-3000:]
        assert "1.0.4" in log and "stays on the ground" in log, log[-3000:]
    finally:
        stop.set()
        bridge.close()
        ros.close()


def test_mock_fleet_takes_off_moves_and_holds():
    from crazyflie_interfaces.msg import VelocityWorld
    from crazyflie_interfaces.srv import Takeoff
    from geometry_msgs.msg import PoseStamped

    domain = _domain(1)
    ros = Ros(domain, "mock_probe")
    node = ros.node
    poses = []
    # On the shared executor the poses arrived in bursts up to ~1 s late while the main thread
    # published (4 of 5 runs failed); on their own executor thread they arrive at 100 Hz.
    ros.dedicated_node("mock_probe_poses").create_subscription(PoseStamped, "/cf1/pose", poses.append, 10)
    vw = node.create_publisher(VelocityWorld, "/cf1/cmd_velocity_world", 10)
    client = node.create_client(Takeoff, "/cf1/takeoff")
    mock = Proc([_binary("mock_fleet"), "--fleet", FLEET, "--duration", "90"], domain)
    try:
        assert mock.ready.wait(30), f"mock not ready; rc={mock.p.poll()}\n{mock.log()}"
        assert _wait(lambda: len(poses) > 5, 20), "no /cf1/pose"
        p0 = poses[-1].pose.position
        assert abs(p0.z) < 1e-9 and abs(p0.y + 1.0) < 1e-9, f"starts on the ground at initial_position: {p0}"
        assert poses[-1].header.frame_id == "world"

        assert _wait(client.service_is_ready, 20), "no /cf1/takeoff"
        req = Takeoff.Request()
        req.height = 0.5
        req.duration.sec = 1
        fut = client.call_async(req)
        assert _wait(fut.done, 10), "takeoff not answered"
        assert _wait(lambda: abs(poses[-1].pose.position.z - 0.5) < 1e-3, 10), poses[-1].pose
        x0 = poses[-1].pose.position.x

        # Publish only once the mock's subscription is matched, or the first samples are lost.
        assert _wait(lambda: vw.get_subscription_count() > 0, 10), "mock never subscribed"
        m = VelocityWorld()
        m.vel.x = 0.3
        t_end = time.monotonic() + 1.0
        while time.monotonic() < t_end:
            vw.publish(m)
            time.sleep(0.02)
        x1 = poses[-1].pose.position.x
        assert x1 - x0 > 0.1, f"pose moved along +x: {x0} -> {x1}"

        time.sleep(1.0)  # > 0.5 s without setpoint: levelled off, velocity decays (τ 0.2 s)
        xa = poses[-1].pose.position.x
        time.sleep(0.7)  # still < 2 s: motors on, holding
        pb = poses[-1].pose.position
        assert abs(pb.x - xa) < 0.02, f"holds after the setpoint timeout: {xa} -> {pb.x}"
        assert abs(pb.z - 0.5) < 0.01, f"height kept: {pb.z}"
    finally:
        mock.close()
        ros.close()
