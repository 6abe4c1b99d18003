"""RIHS01 type hashes: ours (msg/build.rs, printed by `cargo run -p msg --example
type_hashes`) against the ones rosidl_generator_type_description wrote when the ROS 2 Jazzy
wheels and our own interface packages (scripts/ros-env.sh) were built:
`<prefix>/share/<pkg>/msg/<Type>.json` on AMENT_PREFIX_PATH.

Needs: `cargo build -p msg --examples` and the env from `. scripts/ros-env.sh`.
"""

import importlib.util
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
# the bag checker's reader of rosidl's hashes (it checks our bags' hashes the same way)
_spec = importlib.util.spec_from_file_location(
    "check_bag", REPO / "crates" / "bag" / "tests" / "interop" / "check_bag.py")
check_bag = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(check_bag)
rosidl_hash = check_bag.rosidl_hash


def _example() -> Path:
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return target / "debug" / "examples" / "type_hashes"


def test_every_generated_type_hash_equals_rosidls():
    exe = _example()
    if not exe.exists():
        pytest.fail(f"{exe} missing: run `cargo build -p msg --examples`")
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True, timeout=60).stdout
    ours = dict(line.split() for line in out.splitlines())
    assert len(ours) > 20, out
    compared, missing = [], []
    for type_name, h in sorted(ours.items()):
        theirs = rosidl_hash(type_name)
        if theirs is None:
            missing.append(type_name)
            continue
        assert h == theirs, f"{type_name}: ours {h}, rosidl {theirs}"
        compared.append(type_name)
    # every type of our own packages and the std types the suite records must be compared
    for must in ("anseroids_msgs/msg/WakeField", "anseroids_msgs/msg/DroneHealth",
                 "crazyflie_interfaces/msg/FullState", "geometry_msgs/msg/PoseStamped",
                 "motion_capture_tracking_interfaces/msg/NamedPoseArray",
                 "crazyflie_interfaces/srv/Takeoff_Request"):
        assert must in compared, f"{must} not compared (missing: {missing})"
    assert not [m for m in missing if not m.startswith("rcl_interfaces/srv/")], missing
