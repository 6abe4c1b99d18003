"""Chaos flight: the main command's fleet (5 mock drones) through `anseroids launch`, with a
fault schedule from real peers and signals, judged from the bag with `rosbags`.

Needs: `cargo build --workspace --bins` and `. scripts/ros-env.sh`.
Run:   pytest -q -s tests/interop/test_chaos.py   (-s prints the fault timeline and figures)

Schedule, s after formation flight starts (45 s of it in all):
  10  SIGSTOP the bridge for 1.0 s, then SIGCONT (RustDDS's threads may die on the EINTR;
      the bridge must restart its transport before the drones' 2 s commander timeout);
  14  a rogue rclpy publisher on /cf1/cmd_vel for 4 s at 100 Hz: 50 m/s, 100 rad/s, while
      cf1's own controller lives;
  19  one PoseStamped at x = 1e30 m on /cf2/pose (the mock keeps publishing the real one);
  22  SIGKILL cf5's controller (a chain-end follower): the bridge hovers, then lands cf5.
Asserts, from the bag and summary.json: no drone falls (motors never stop in the air), every
drone lands, no setpoint exceeds the lab speed cap or the turn-rate bound, the rogue and the
outlier are counted, cf5's controller death is reported, and the other four end in a V or an
echelon (the time it took after the last fault is printed).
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
FORMATION_S = 45
LAB_SPEED_MAX = 1.5  # m/s, lab.max_speed_mps default
OMEGA_MAX_DEG = math.degrees(1.0)  # params.omega_max = 1 rad/s, firmware units deg/s
LAST_FAULT_S = 22.0


def _binary(name: str) -> Path:
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    path = target / "debug" / name
    if not path.exists():
        pytest.fail(f"{path} missing: run `cargo build --workspace --bins` first")
    return path


def _domain() -> int:
    raw = os.environ.get("ANSEROIDS_TEST_DOMAIN_ID")
    return int(raw) + 40 if raw else random.randint(100, 200)


def _children(pid: int) -> dict[int, str]:
    """{pid: command line} of the processes whose parent is `pid`."""
    out = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
            ppid = int(stat[stat.rfind(")") + 2 :].split()[1])
            if ppid == pid:
                out[int(d.name)] = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except (OSError, ValueError, IndexError):
            continue
    return out


def _node_pid(launch_pid: int, *needles: str) -> int:
    for pid, cmd in _children(launch_pid).items():
        if all(n in cmd for n in needles):
            return pid
    raise AssertionError(f"no child of {launch_pid} with {needles}: {_children(launch_pid)}")


class Rogue:
    """An rclpy node on the flight's domain: a rogue cmd_vel writer and a pose spoofer."""

    def __init__(self, domain):
        import rclpy
        from geometry_msgs.msg import PoseStamped, Twist

        self.rclpy = rclpy
        self.ctx = rclpy.context.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node("chaos_rogue", context=self.ctx)
        self.Twist, self.PoseStamped = Twist, PoseStamped
        self.cmd = self.node.create_publisher(Twist, "/cf1/cmd_vel", 10)
        self.pose = self.node.create_publisher(PoseStamped, "/cf2/pose", 10)

    def flood_cmd_vel(self, seconds: float):
        t = self.Twist()
        t.linear.x, t.angular.z = 50.0, 100.0
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.cmd.publish(t)
            time.sleep(0.01)

    def spoof_pose(self):
        p = self.PoseStamped()
        p.header.frame_id = "world"
        p.header.stamp = self.node.get_clock().now().to_msg()
        p.pose.position.x, p.pose.position.z = 1e30, 0.5
        p.pose.orientation.w = 1.0
        for _ in range(3):  # best-effort subscribers: make sure one lands
            self.pose.publish(p)
            time.sleep(0.01)

    def close(self):
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.ctx)


def _read_bag(bag: Path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    poses = {d: [] for d in DRONES}  # (t s, z m)
    setpoints = []  # (drone, |v| m/s, yaw rate deg/s)
    health = {d: [] for d in DRONES}  # (t, state, msg)
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for conn, ts, raw in reader.messages():
            drone, _, suffix = conn.topic.strip("/").partition("/")
            if drone not in poses:
                continue
            if suffix == "pose":
                m = reader.deserialize(raw, conn.msgtype)
                # the publisher's stamp: log times bunch up when the recorder drains a batch
                stamp = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
                if abs(m.pose.position.x) < 1e3:
                    poses[drone].append((stamp, m.pose.position.z))
            elif suffix == "cmd_velocity_world":
                m = reader.deserialize(raw, conn.msgtype)
                v = math.sqrt(m.vel.x**2 + m.vel.y**2 + m.vel.z**2)
                setpoints.append((drone, v, m.yaw_rate))
            elif suffix == "cmd_full_state":  # the fleet's default setpoint type
                m = reader.deserialize(raw, conn.msgtype)
                lin = m.twist.linear
                v = math.sqrt(lin.x**2 + lin.y**2 + lin.z**2)
                setpoints.append((drone, v, math.degrees(m.twist.angular.z)))
            elif suffix == "health":
                m = reader.deserialize(raw, conn.msgtype)
                health[drone].append((ts * 1e-9, m.state, m))
    return poses, setpoints, health


def _launch(domain: int, out: Path, duration: int) -> subprocess.Popen:
    cmd = [_binary("anseroids"), "launch", FLEET, "--duration", str(duration), "--out", out]
    cmd += ["--no-plots", "--domain-id", str(domain)]
    return subprocess.Popen(
        [str(c) for c in cmd],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=dict(os.environ, RUST_LOG="info"),
    )


def _follow(proc: subprocess.Popen, lines: list) -> threading.Event:
    """Collects `proc`'s output into `lines`; the event is set once formation flight starts."""
    formation = threading.Event()

    def pump():
        for line in proc.stdout:
            lines.append(line)
            if "every drone up: formation flight" in line:
                formation.set()

    threading.Thread(target=pump, daemon=True).start()
    return formation


def _chaos_flight(tmp_path: Path, attempt: int) -> str:
    """One chaos flight; asserts every safety property and returns the final shape."""
    domain = _domain() + attempt
    out = tmp_path / f"chaos{attempt}"
    launch = _launch(domain, out, FORMATION_S)
    lines = []
    formation = _follow(launch, lines)
    rogue = None
    timeline = []
    try:
        assert formation.wait(90), "no formation flight:\n" + "".join(lines[-40:])
        t0 = time.monotonic()

        def at(s):
            time.sleep(max(0.0, t0 + s - time.monotonic()))
            timeline.append(f"{time.monotonic() - t0:5.1f} s")

        rogue = Rogue(domain)
        bridge = _node_pid(launch.pid, "fleet-bridge")
        at(10.0)
        os.kill(bridge, signal.SIGSTOP)
        time.sleep(1.0)
        os.kill(bridge, signal.SIGCONT)
        timeline[-1] += ": bridge SIGSTOP 1 s"
        at(14.0)
        timeline[-1] += ": rogue /cf1/cmd_vel for 4 s"
        rogue.flood_cmd_vel(4.0)
        at(19.0)
        rogue.spoof_pose()
        timeline[-1] += ": 1e30 m pose on /cf2/pose"
        at(LAST_FAULT_S)
        os.kill(_node_pid(launch.pid, "anseroid", "--id cf5"), signal.SIGKILL)
        timeline[-1] += ": SIGKILL cf5's controller"
        launch.wait(timeout=FORMATION_S + 60)
    finally:
        if rogue is not None:
            rogue.close()
        if launch.poll() is None:
            launch.send_signal(signal.SIGINT)
            launch.wait(timeout=30)
    log = "".join(lines)
    print("\n".join(["fault timeline (s after formation start):"] + timeline))
    assert launch.returncode == 1, f"a node died, so launch exits 1; got {launch.returncode}\n{log[-3000:]}"

    import json

    summary = json.loads((out / "summary.json").read_text())
    faults = summary["faults"]
    assert summary["verdict"] == "faults", summary["verdict"]
    assert "cf5/anseroid" in faults["node_deaths"], faults
    assert faults["left"].get("cf5", {}).get("reason") == "controller_died", faults["left"]
    assert faults["bridge"]["cf1"]["intruder_commands"] > 100, faults["bridge"]
    # from a second publisher it is an impostor before it is an outlier: dropped either way
    cf2 = faults["bridge"].get("cf2", {})
    assert cf2.get("outlier_poses", 0) + cf2.get("impostor_poses", 0) >= 1, faults["bridge"]
    assert "cf1" not in faults["left"] and "cf2" not in faults["left"], faults["left"]
    restarts = faults["transport_restarts"].get("fleet_bridge", 0)
    print(f"bridge transport restarts after SIGSTOP: {restarts}")

    poses, setpoints, health = _read_bag(out / "bag")
    for d in DRONES:
        zs = poses[d]
        assert len(zs) > 1000, f"{d}: {len(zs)} poses"
        # motors never stop in the air: no descent faster than a landing (0.5 m over 3 s)
        fastest = max(
            (z0 - z1) / (t1 - t0)
            for (t0, z0), (t1, z1) in zip(zs, zs[10:])
            if t1 > t0
        )
        assert fastest < 0.5, f"{d} fell at {fastest:.2f} m/s"
        assert zs[-1][1] < 0.05, f"{d} ends at z = {zs[-1][1]:.2f} m: not landed"
        states = [s for _, s, _ in health[d]]
        assert states and states[-1] == 5, f"{d} final health state {states[-1:]} (5 = LANDED)"
    fastest_sp = max(v for _, v, _ in setpoints)
    fastest_turn = max(abs(w) for _, _, w in setpoints)
    print(f"fastest setpoint {fastest_sp:.2f} m/s, fastest turn {fastest_turn:.1f} deg/s")
    assert fastest_sp <= LAB_SPEED_MAX + 1e-6
    assert fastest_turn <= OMEGA_MAX_DEG + 1e-3
    shape = summary["final_shape"]
    emerged = summary["emergence_time_s"]
    if emerged is not None and emerged <= LAST_FAULT_S:
            print(f"final shape {shape}, held from {emerged} s through the last fault")
    else:
        after = "never" if emerged is None else f"{emerged - LAST_FAULT_S:.1f} s after the last fault"
        print(f"final shape {shape}, re-formed at {emerged} s ({after})")
    return shape


def test_chaos_flight_every_drone_lands_and_the_rest_reform(tmp_path):
    # Safety is asserted on every flight; the shape gets a second flight, as the main
    # command's e2e test does (the V forms in 14 of 16 undisturbed flights).
    shape = _chaos_flight(tmp_path, 0)
    if shape not in ("V", "echelon"):
        print(f"final shape {shape}: flying the chaos schedule once more")
        shape = _chaos_flight(tmp_path, 1)
    assert shape in ("V", "echelon"), shape


def test_a_second_launch_on_the_same_domain_refuses_to_take_off(tmp_path):
    """Two launches forced onto one domain: the second bridge names the first's participants
    and refuses to take off; the first flies on, its nodes dropping the second's poses and
    commands (pinned publishers) and counting them."""
    domain = _domain() + 1
    first = _launch(domain, tmp_path / "first", 20)
    first_out = []
    up = _follow(first, first_out)
    try:
        assert up.wait(90), "first launch never flew:\n" + "".join(first_out[-40:])
        second = _launch(domain, tmp_path / "second", 5)
        out, _ = second.communicate(timeout=120)
        first.wait(timeout=90)
    finally:
        if first.poll() is None:
            first.send_signal(signal.SIGINT)
            first.wait(timeout=30)
    assert second.returncode == 1, out[-3000:]
    assert "refusing to take off" in out, out[-3000:]
    # which conflicts are seen first depends on discovery order; at least one is named
    assert "already written by" in out or "participants publish" in out, out[-3000:]
    takeoffs = [l for l in out.splitlines() if "takeoff" in l and "mock_fleet" in l and "accepted" in l]
    assert not takeoffs, f"the second launch took off: {takeoffs[:3]}"
    import json

    summary = json.loads((tmp_path / "first" / "summary.json").read_text())
    assert first.returncode == 0, "".join(first_out[-40:])
    bridge = summary["faults"]["bridge"]
    dropped = sum(c["impostor_poses"] + c["intruder_commands"] for c in bridge.values())
    print(f"first launch: {summary['final_shape']}, dropped {dropped} samples of the second")
    assert not summary["faults"]["left"], summary["faults"]["left"]
