#!/usr/bin/env python3
"""Independent check of a rosbag2 folder with the Python `rosbags` reader.

CLI:    check_bag.py BAGDIR [--expect-topic NAME ...]
pytest: set ANSEROIDS_BAG_DIR (and optionally ANSEROIDS_BAG_TOPICS=/a,/b) and run
        `pytest crates/bag/tests/interop/check_bag.py`; without the variable the test
        is skipped. Other code can call `check_bag(path, expected_topics)`.

It asserts that every expected topic is present, that per-topic message counts in
metadata.yaml equal the messages actually read, that the totals agree, and that every
message deserialises with the types `AnyReader` registers from the ros2msg schemas
stored in the MCAP, and that every topic carries its REP-2011 type hash
(`type_description_hash`, RIHS01), equal to the one rosidl wrote for that type where its
`share/<pkg>/msg/<Type>.json` is on AMENT_PREFIX_PATH. Exits non-zero on any failure.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
from collections import Counter
from pathlib import Path



def rosidl_hash(type_name: str) -> str | None:
    """The RIHS01 hash rosidl wrote for `pkg/msg/Type` or `pkg/srv/Srv_Request` (None when no
    prefix on AMENT_PREFIX_PATH has its json; a service's parts are in `<Srv>.json`)."""
    pkg, kind, name = type_name.split("/")
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        f = Path(prefix) / "share" / pkg / kind / f"{name}.json"
        if not f.exists() and kind == "srv":
            f = Path(prefix) / "share" / pkg / kind / f"{name.rsplit('_', 1)[0]}.json"
        if f.exists():
            for h in json.loads(f.read_text())["type_hashes"]:
                if h["type_name"] == type_name:
                    return h["hash_string"]
    return None


def _load_metadata(path: Path) -> dict:
    from ruamel.yaml import YAML

    return YAML(typ="safe").load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def check_bag(path: Path, expected_topics: list[str] | tuple[str, ...] = ()) -> dict[str, int]:
    """Returns {topic: count}; raises AssertionError describing the first failure."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    meta = _load_metadata(path)
    meta_counts = {
        t["topic_metadata"]["name"]: int(t["message_count"]) for t in meta["topics_with_message_count"]
    }
    meta_types = {t["topic_metadata"]["name"]: t["topic_metadata"]["type"] for t in meta["topics_with_message_count"]}

    # The Jazzy store supplies std types; AnyReader adds whatever the bag's schemas define.
    typestore = get_typestore(Stores.ROS2_JAZZY)
    read_counts: Counter[str] = Counter()
    with AnyReader([path], default_typestore=typestore) as reader:
        reader_topics = {c.topic: c.msgtype for c in reader.connections}
        for topic in expected_topics:
            assert topic in reader_topics, f"expected topic {topic} missing; bag has {sorted(reader_topics)}"
        for topic, msgtype in reader_topics.items():
            assert meta_types.get(topic) == msgtype, f"{topic}: type {msgtype} vs metadata {meta_types.get(topic)}"
        for c in reader.connections:
            assert re.fullmatch(r"RIHS01_[0-9a-f]{64}", c.digest or ""), f"{c.topic}: type hash {c.digest!r}"
            want = rosidl_hash(c.msgtype)
            assert want is None or c.digest == want, f"{c.topic}: type hash {c.digest}, rosidl's {want}"
        for conn, _timestamp, raw in reader.messages():
            # deserialize raises on any layout mismatch or truncated payload
            reader.deserialize(raw, conn.msgtype)
            read_counts[conn.topic] += 1
        assert reader.message_count == sum(read_counts.values()), (
            f"reader.message_count {reader.message_count} != read {sum(read_counts.values())}"
        )

    for topic, count in meta_counts.items():
        assert read_counts.get(topic, 0) == count, f"{topic}: metadata.yaml says {count}, read {read_counts.get(topic, 0)}"
    assert set(read_counts) <= set(meta_counts), f"topics not in metadata: {set(read_counts) - set(meta_counts)}"
    assert int(meta["message_count"]) == sum(read_counts.values()), (
        f"metadata message_count {meta['message_count']} != read {sum(read_counts.values())}"
    )
    return dict(read_counts)


def test_bag_from_env() -> None:
    """pytest entry point: checks the bag named by ANSEROIDS_BAG_DIR."""
    import pytest

    bag = os.environ.get("ANSEROIDS_BAG_DIR")
    if not bag:
        pytest.skip("ANSEROIDS_BAG_DIR not set")
    topics = [t for t in os.environ.get("ANSEROIDS_BAG_TOPICS", "").split(",") if t]
    check_bag(Path(bag), topics)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bagdir", type=Path)
    parser.add_argument("--expect-topic", action="append", default=[], metavar="NAME")
    args = parser.parse_args(argv)
    try:
        counts = check_bag(args.bagdir, args.expect_topic)
    except AssertionError as exc:
        print(f"FAIL {args.bagdir}: {exc}", file=sys.stderr)
        return 1
    except Exception as exc:  # rosbags ReaderError, deserialisation errors, I/O
        print(f"FAIL {args.bagdir}: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    meta = _load_metadata(args.bagdir)
    print(f"OK {args.bagdir}: {sum(counts.values())} messages, ros_distro={meta.get('ros_distro')}, "
          f"version={meta.get('version')}")
    for topic in sorted(counts):
        print(f"  {topic}: {counts[topic]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
