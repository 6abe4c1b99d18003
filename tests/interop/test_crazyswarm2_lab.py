"""A real crazyswarm2 lab's surprises, against rclpy stand-ins and the firmware-like mock.

Needs: `cargo build --workspace --bins` and `. scripts/ros-env.sh`.

(a) rclpy plays crazyswarm2's server *node* `crazyflie_server`, whose parameters
    `<name>.params.stabilizer.controller` say Mellinger (2), as crazyswarm2 declares them:
    with `lab.setpoint: velocity_world` the bridge reads them, keeps every drone on the ground,
    names drone, controller and fix, and exits 8; with `full_state` every drone takes off and
    `cmd_full_state` streams finite setpoints; cf1, of a brushless type, is armed (`/cf1/arm`)
    before its take-off and no other drone is.
(b) the mock fleet as crazyswarm2's Python server (`mock.firmware.server_start:
    all_or_nothing`) with cf3's link failing: no drone's services ever appear, and the bridge
    exits 1 naming the Python server's all-or-nothing start.
"""

import threading
import time

from test_bridge import DRONES, FLEET, Proc, Ros, _binary, _domain, _pose_msg, _wait


def _fleet(tmp_path, name, setpoint, backend="crazyswarm2", mock_firmware=None):
    text = FLEET.read_text()
    text = text.replace("backend: mock", f"backend: {backend}")
    text = text.replace("setpoint: full_state", f"setpoint: {setpoint}")
    # cf1 is a brushless Crazyflie: its type says so
    text = text.replace(
        'cf1: {enabled: true, uri: "radio://0/80/2M/E7E7E7E701", initial_position: [0.0, -1.0, 0.0], type: cf21}',
        'cf1: {enabled: true, uri: "radio://0/80/2M/E7E7E7E701", initial_position: [0.0, -1.0, 0.0], type: cf21bl}',
    )
    text = text.replace(
        "robot_types:\n",
        "robot_types:\n  cf21bl:\n    motion_capture: {tracking: librigidbodytracker, marker: default_single_marker, dynamics: default}\n",
    )
    if mock_firmware:
        text = text.replace("  seed: 1\n", "  seed: 1\n  firmware: " + mock_firmware + "\n")
    path = tmp_path / name
    path.write_text(text)
    return path


class MellingerServer:
    """crazyswarm2's server node with Mellinger on every drone: services, setpoint topics, poses."""

    def __init__(self, domain):
        from crazyflie_interfaces.msg import FullState, VelocityWorld
        from crazyflie_interfaces.srv import Arm, Land, NotifySetpointsStop, Takeoff
        from geometry_msgs.msg import PoseStamped
        from std_srvs.srv import Empty

        self.ros = Ros(domain, "crazyflie_server")
        node = self.ros.node
        self.calls = []  # (monotonic, drone, service)
        self.full = {d: [] for d in DRONES}
        lock = threading.Lock()

        def handler(drone, service):
            def h(request, response):
                with lock:
                    self.calls.append((time.monotonic(), drone, service))
                return response

            return h

        self.pubs = {}
        for d in DRONES:
            node.declare_parameter(f"{d}.params.stabilizer.controller", 2)
            for srv, name in [(Takeoff, "takeoff"), (Land, "land"), (Arm, "arm"),
                              (NotifySetpointsStop, "notify_setpoints_stop"), (Empty, "emergency")]:
                node.create_service(srv, f"/{d}/{name}", handler(d, name))
            node.create_subscription(VelocityWorld, f"/{d}/cmd_velocity_world", lambda m: None, 10)
            node.create_subscription(FullState, f"/{d}/cmd_full_state", self.full[d].append, 10)
            self.pubs[d] = node.create_publisher(PoseStamped, f"/{d}/pose", 10)
        self.stop = threading.Event()
        threading.Thread(target=self._poses, daemon=True).start()

    def _poses(self):
        while not self.stop.is_set():
            up = {d for _, d, s in self.calls if s == "takeoff"}
            for i, d in enumerate(DRONES):
                self.pubs[d].publish(_pose_msg(0.0, -1.0 + 0.5 * i, 0.5 if d in up else 0.0, 0.0))
            time.sleep(0.02)

    def services(self, drone):
        return [s for _, d, s in self.calls if d == drone]

    def close(self):
        self.stop.set()
        self.ros.close()


def test_a_mellinger_lab_refuses_velocity_setpoints_and_flies_full_state(tmp_path):
    domain = _domain(20)
    server = MellingerServer(domain)
    try:
        vel = _fleet(tmp_path, "vel.yaml", "velocity_world")
        bridge = Proc([_binary("fleet_bridge"), "--fleet", vel, "--wait-services", "10"], domain)
        try:
            assert _wait(lambda: bridge.p.poll() is not None, 45), f"bridge still running:\n{bridge.log()}"
            log = "".join(bridge.err)
            assert bridge.p.returncode == 8, f"rc {bridge.p.returncode}:\n{log[-3000:]}"
            for d in DRONES:
                assert f"drone {d}: stabilizer.controller is Mellinger (2) (read from the drone)" in log, log[-3000:]
                assert "takeoff" not in server.services(d), f"{d} took off"
            assert "lab.setpoint: full_state" in log
        finally:
            bridge.close()

        full = _fleet(tmp_path, "full.yaml", "full_state")
        bridge = Proc([_binary("fleet_bridge"), "--fleet", full, "--wait-services", "10"], domain)
        try:
            assert bridge.ready.wait(45), f"bridge not ready; rc={bridge.p.poll()}:\n{bridge.log()}"
            assert _wait(lambda: all("takeoff" in server.services(d) for d in DRONES), 15), (
                f"{server.calls}\n{bridge.log()}"
            )
            # formation: the bridge streams once every drone is up (take-off 2 s + settle)
            assert _wait(lambda: all(len(server.full[d]) > 20 for d in DRONES), 20), bridge.log()
            m = server.full["cf3"][-1]
            assert abs(m.pose.position.z - 0.5) < 1e-6, "the flight height is the reference's z"
            assert abs(m.pose.position.y) < 0.1, f"cf3's reference stays near its pose: {m.pose.position}"
            cf1 = server.services("cf1")
            assert cf1.index("arm") < cf1.index("takeoff"), f"cf1 armed before its take-off: {cf1}"
            assert all("arm" not in server.services(d) for d in DRONES[1:]), server.calls
        finally:
            bridge.close()
    finally:
        server.close()


def test_the_python_servers_all_or_nothing_start_is_named_when_one_link_fails(tmp_path):
    domain = _domain(21)
    fleet = _fleet(
        tmp_path, "python_server.yaml", "full_state", backend="mock",
        mock_firmware="{server_start: all_or_nothing, connect_s: 0.2, connect_fail: [cf3]}",
    )
    mock = Proc([_binary("mock_fleet"), "--fleet", fleet], domain)
    bridge = Proc([_binary("fleet_bridge"), "--fleet", fleet, "--wait-services", "4"], domain)
    try:
        assert _wait(lambda: bridge.p.poll() is not None, 40), f"bridge still running:\n{bridge.log()}"
        log = "".join(bridge.err)
        assert bridge.p.returncode == 1, f"rc {bridge.p.returncode}:\n{log[-3000:]}"
        assert "no drone's crazyswarm2 services appeared" in log and "crazyflie_server_py" in log, log[-3000:]
        for d in DRONES:
            assert f"/{d}/takeoff not matched" in log, f"{d} not reported:\n{log[-3000:]}"
        assert "services up" not in "".join(mock.err), "the mock served nobody"
    finally:
        bridge.close()
        mock.close()
