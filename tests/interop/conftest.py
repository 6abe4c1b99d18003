"""Shared fixtures of the interop tests."""

import pytest


@pytest.fixture(scope="module")
def rclpy_probe(domain_id):
    """An rclpy node on the module's `domain_id` in a context of its own, with its own
    executor (`node.ex`): spin it with `node.ex.spin_once(...)`."""
    import rclpy

    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    node = rclpy.create_node("interop_probe", context=ctx)
    node.ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
    node.ex.add_node(node)
    try:
        yield node
    finally:
        node.ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
