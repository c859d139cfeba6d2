#!/usr/bin/env python3
"""rclpy side of the interop tests: each subcommand does one thing a ROS 2 user
would do against an arm_planner node and prints one JSON object on stdout.

Exit status: 0 when the check ran (the Rust test judges the JSON), 2 on timeout.
"""
import argparse
import json
import sys
import time

import rclpy
import rclpy.executors
from rclpy.node import Node
from rclpy.qos import (QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy,
                       qos_profile_sensor_data)


def out(obj):
    print(json.dumps(obj), flush=True)


def spin_until(node, pred, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
        if pred():
            return True
    return False


def wait_matched(node, pub, timeout):
    return spin_until(node, lambda: pub.get_subscription_count() > 0, timeout)


def cmd_pub_instruction(node, a):
    from std_msgs.msg import String
    # As `ros2 topic pub --once /instruction std_msgs/String "{data: ...}"`: wait for a
    # matching subscription, publish once, give reliable delivery a moment.
    durability = DurabilityPolicy.TRANSIENT_LOCAL if a.durability == "transient_local" else DurabilityPolicy.VOLATILE
    qos = QoSProfile(depth=a.depth, reliability=ReliabilityPolicy.RELIABLE, durability=durability)
    pub = node.create_publisher(String, "/instruction", qos)
    if not wait_matched(node, pub, a.timeout):
        out({"error": "no subscription matched /instruction"})
        return 2
    pub.publish(String(data=a.data))
    spin_until(node, lambda: False, 0.5)
    out({"published": a.data})
    return 0


def cmd_echo_joint_states(node, a):
    from sensor_msgs.msg import JointState
    qos = qos_profile_sensor_data if a.qos == "sensor_data" else 10
    got = []

    def cb(msg):
        got.append((time.monotonic(), msg))

    node.create_subscription(JointState, a.topic, cb, qos)
    if not spin_until(node, lambda: len(got) >= a.count, a.timeout):
        out({"error": f"only {len(got)} JointState messages", "count": len(got)})
        return 2
    t0, first = got[0]
    t1, last = got[-1]
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in got]
    out({
        "count": len(got),
        "rate_hz": (len(got) - 1) / (t1 - t0) if t1 > t0 else 0.0,
        "stamp_rate_hz": (len(got) - 1) / (stamps[-1] - stamps[0]) if stamps[-1] > stamps[0] else 0.0,
        "names": list(first.name),
        "positions": list(first.position),
        "velocities": list(first.velocity),
        "frame_ids": [m.header.frame_id for _, m in got],
    })
    return 0


def subgoal_array():
    from arm_planner_msgs.msg import Subgoal, SubgoalArray
    from geometry_msgs.msg import Point
    msg = SubgoalArray()
    msg.header.stamp.sec = 1_700_000_000
    msg.header.stamp.nanosec = 123_456_789
    msg.header.frame_id = "base_link"
    msg.task_id = "task-42"
    msg.instruction = "把红色方块放到蓝色箱子里 (put the red block in the blue bin)"
    msg.planner = "offline"
    for i, (kind, desc) in enumerate([(Subgoal.MOVE_CART, "above red block"),
                                      (Subgoal.CLOSE_GRIPPER, "red block"),
                                      (Subgoal.MOVE_HOME, "")]):
        s = Subgoal()
        s.action_type = kind
        s.target_description = desc
        s.position = Point(x=0.4 + i * 0.01, y=-0.125, z=0.2 - i * 1e-9)
        s.tolerance = 0.005
        s.speed_scale = 0.5 + i * 0.1
        msg.subgoals.append(s)
    return msg


def task_status():
    from arm_planner_msgs.msg import TaskStatus
    msg = TaskStatus()
    msg.header.stamp.sec = 12
    msg.header.stamp.nanosec = 999_999_999
    msg.task_id = "task-42"
    msg.state = TaskStatus.FAILED
    msg.current_subgoal = 3
    msg.total_subgoals = 7
    msg.message = "joint2 would leave its limit: 4.7 > 4.6251"
    msg.path_length = 1.2345678901234
    msg.elapsed = 16.5
    return msg


def to_dict(msg):
    """A message as plain JSON values (rosidl_runtime_py is not among the wheels)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {f: to_dict(getattr(msg, f)) for f in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple)) or type(msg).__name__ == "array":
        return [to_dict(x) for x in msg]
    return msg


def cmd_roundtrip(node, a):
    from arm_planner_msgs.msg import SubgoalArray, TaskStatus
    if a.kind == "subgoals":
        typ, topic, qos, sent = SubgoalArray, "/subgoals", 10, subgoal_array()
    else:
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        typ, topic, sent = TaskStatus, "/task_status", task_status()
    got = []
    node.create_subscription(typ, topic + "_echo", lambda m: got.append(m), qos)
    pub = node.create_publisher(typ, topic, qos)
    if not wait_matched(node, pub, a.timeout):
        out({"error": f"no subscription matched {topic}"})
        return 2
    pub.publish(sent)
    if not spin_until(node, lambda: got, a.timeout):
        out({"error": f"nothing came back on {topic}_echo"})
        return 2
    out({"sent": to_dict(sent), "received": to_dict(got[0]), "equal": got[0] == sent})
    return 0


def cmd_graph(node, a):
    def found():
        return (a.name, a.ns) in node.get_node_names_and_namespaces()
    ok = spin_until(node, found, a.timeout)
    # Topics of a remote node show up a little after the node itself.
    spin_until(node, lambda: False, 1.0)
    topics = {}
    try:
        for name, types in node.get_publisher_names_and_types_by_node(a.name, a.ns):
            topics.setdefault(name, {"types": types})["pub"] = True
        for name, types in node.get_subscriber_names_and_types_by_node(a.name, a.ns):
            topics.setdefault(name, {"types": types})["sub"] = True
    except Exception as e:  # node not found
        out({"found": ok, "nodes": node.get_node_names_and_namespaces(), "error": str(e)})
        return 0
    out({"found": ok, "nodes": node.get_node_names_and_namespaces(), "topics": topics,
         "all_topics": dict(node.get_topic_names_and_types())})
    return 0


def cmd_watch_node(node, a):
    """Streams {"k": "present"} once the node is in the graph, then {"k": "gone", "t": T}
    (wall clock) when it has left it."""
    def present():
        return (a.name, a.ns) in node.get_node_names_and_namespaces()
    if not spin_until(node, present, a.timeout):
        out({"error": f"{a.ns}/{a.name} never appeared", "nodes": node.get_node_names_and_namespaces()})
        return 2
    out({"k": "present"})
    if not spin_until(node, lambda: not present(), 120.0):
        out({"error": f"{a.ns}/{a.name} never left the graph"})
        return 2
    out({"k": "gone", "t": time.time()})
    return 0


def cmd_params(node, a):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from rcl_interfaces.msg import Log
    logs = []
    node.create_subscription(Log, "/rosout", lambda m: logs.append(m),
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    client = AsyncParameterClient(node, a.node)
    if not client.wait_for_services(timeout_sec=a.timeout):
        out({"error": "parameter services not available"})
        return 2

    def call(fut):
        rclpy.spin_until_future_complete(node, fut, timeout_sec=a.timeout)
        if not fut.done():
            raise TimeoutError("service call timed out")
        return fut.result()

    res = {}
    res["list"] = sorted(call(client.list_parameters()).result.names)
    vals = call(client.get_parameters(["joint_state_rate", "label", "joint_names"])).values
    res["get"] = {"joint_state_rate": vals[0].double_value, "label": vals[1].string_value,
                  "joint_names": list(vals[2].string_array_value)}
    r = call(client.set_parameters([Parameter("label", Parameter.Type.STRING, "changed")])).results[0]
    res["set_ok"] = {"successful": r.successful, "reason": r.reason}
    res["after_set"] = call(client.get_parameters(["label"])).values[0].string_value
    r = call(client.set_parameters([Parameter("joint_state_rate", Parameter.Type.STRING, "fast")])).results[0]
    res["set_wrong_type"] = {"successful": r.successful, "reason": r.reason}
    r = call(client.set_parameters([Parameter("robot_model", Parameter.Type.STRING, "ur5")])).results[0]
    res["set_read_only"] = {"successful": r.successful, "reason": r.reason}
    r = call(client.set_parameters([Parameter("joint_state_rate", Parameter.Type.DOUBLE, 5000.0)])).results[0]
    res["set_out_of_range"] = {"successful": r.successful, "reason": r.reason}
    r = call(client.set_parameters([Parameter("no_such_param", Parameter.Type.BOOL, True)])).results[0]
    res["set_unknown"] = {"successful": r.successful, "reason": r.reason}
    res["after_refusals"] = call(client.get_parameters(["joint_state_rate"])).values[0].double_value
    descs = call(client.describe_parameters(["joint_state_rate", "robot_model"])).descriptors
    res["describe"] = {d.name: {"type": d.type, "description": d.description, "read_only": d.read_only,
                                "range": [[x.from_value, x.to_value] for x in d.floating_point_range]}
                       for d in descs}
    types = call(client.get_parameter_types(["joint_state_rate", "label", "joint_names", "nope"])).types
    res["types"] = list(types)
    # Both lines the test looks for (the refusals come after the set: waiting for the set
    # alone lost them on a loaded machine).
    spin_until(node, lambda: any("parameter label set" in m.msg for m in logs)
               and any("refused parameter change" in m.msg for m in logs), 5.0)
    res["rosout"] = [{"name": m.name, "level": m.level, "msg": m.msg} for m in logs]
    out(res)
    return 0


def cmd_echo_pong(node, a):
    from std_msgs.msg import Header
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(Header, "/pong", qos)
    node.create_subscription(Header, "/ping", lambda m: pub.publish(m), qos)
    out({"ready": True})
    end = time.monotonic() + a.timeout
    while rclpy.ok() and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
    return 0


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--timeout", type=float, default=15.0)
    sub = p.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("pub-instruction")
    s.add_argument("--data", required=True)
    s.add_argument("--durability", default="volatile")
    s.add_argument("--depth", type=int, default=10)
    s = sub.add_parser("echo-joint-states")
    s.add_argument("--qos", default="default")
    s.add_argument("--count", type=int, default=200)
    s.add_argument("--topic", default="/joint_states")
    s = sub.add_parser("roundtrip")
    s.add_argument("kind", choices=["subgoals", "task_status"])
    s = sub.add_parser("graph")
    s.add_argument("--name", required=True)
    s.add_argument("--ns", default="/")
    s = sub.add_parser("watch-node")
    s.add_argument("--name", required=True)
    s.add_argument("--ns", default="/")
    s = sub.add_parser("params")
    s.add_argument("--node", required=True)
    sub.add_parser("echo-pong")
    a = p.parse_args()
    rclpy.init()
    node = Node("interop_" + a.cmd.replace("-", "_"))
    try:
        return globals()["cmd_" + a.cmd.replace("-", "_")](node, a)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        return 0  # stopped by SIGINT/SIGTERM from the test: a normal end
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
