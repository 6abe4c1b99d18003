"""Our interface packages in a lab's colcon workspace beside upstream's crazyswarm2 and
motion_capture_tracking: colcon must see anseroids_msgs and exactly one crazyflie_interfaces
and one motion_capture_tracking_interfaces (upstream's), and never report a duplicate. Our
mirrors (subsets, for the Rust crate and the interop tests) carry a COLCON_IGNORE.

Needs: colcon-core, colcon-ros, colcon-recursive-crawl (scripts/ros-env.sh installs them).
"""

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

PKG = """<?xml version="1.0"?>
<package format="3">
  <name>{name}</name>
  <version>1.0.5</version>
  <description>stand-in for upstream's package</description>
  <maintainer email="maintainers@example.org">upstream</maintainer>
  <license>MIT</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <export><build_type>ament_cmake</build_type></export>
</package>
"""


def test_a_crazyswarm2_workspace_sees_upstreams_interfaces_and_ours_once(tmp_path):
    src = tmp_path / "ws" / "src"
    for up in ("crazyswarm2/crazyflie_interfaces",
               "motion_capture_tracking/motion_capture_tracking_interfaces"):
        d = src / up
        d.mkdir(parents=True)
        (d / "package.xml").write_text(PKG.format(name=d.name))
    (src / "anseroids").symlink_to(REPO / "msg")
    r = subprocess.run([sys.executable, "-m", "colcon", "list", "--base-paths", str(src)],
                       capture_output=True, text=True, timeout=120,
                       env=dict(os.environ, COLCON_LOG_PATH=str(tmp_path / "log")))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "Duplicate" not in r.stdout + r.stderr, r.stdout + r.stderr
    rows = [line.split("\t") for line in r.stdout.splitlines() if line.strip()]
    by_name = {}
    for name, path, *_ in rows:
        by_name.setdefault(name, []).append(path)
    assert by_name.get("anseroids_msgs") == [str(src / "anseroids" / "anseroids_msgs")], rows
    assert by_name.get("crazyflie_interfaces") == [str(src / "crazyswarm2/crazyflie_interfaces")], rows
    assert by_name.get("motion_capture_tracking_interfaces") == [
        str(src / "motion_capture_tracking/motion_capture_tracking_interfaces")], rows
