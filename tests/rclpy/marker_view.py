#!/usr/bin/env python3
"""rclpy side of the visualization test: what RViz would be given. Streams, one JSON
object per line on stdout, stamped with the wall clock:

  {"k": "markers", "t": T, "markers": [{"ns", "id", "type", "action", "frame", "pos": [x, y, z],
        "quat": [x, y, z, w], "scale": [x, y, z], "rgba": [r, g, b, a], "points": [[x, y, z], ...],
        "text": s}, ...]}                                          every /cell_markers
  {"k": "scene", "t": T, "objects": [{"id", "kind", "color", "pos", "size", "yaw"}, ...]}  /scene
  {"k": "plan", "t": T, "id": task, "subgoals": [[action, x, y, z, tolerance], ...]}               /subgoals
  {"k": "s", "t": T, "id": task, "state": n}                                       /task_status

and publishes {"instruction": "text"} from stdin on /instruction ({"k": "sent"} after it).
{"k": "ready"} comes once the subscriptions exist.
"""
import json
import sys
import threading
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy

lock = threading.Lock()


def out(obj):
    obj.setdefault("t", time.time())
    with lock:
        sys.stdout.write(json.dumps(obj) + "\n")
        sys.stdout.flush()


def xyz(p):
    return [p.x, p.y, p.z]


def main():
    rclpy.init()
    node = Node("marker_view")
    from arm_planner_msgs.msg import Scene, SubgoalArray, TaskStatus
    from std_msgs.msg import String
    from visualization_msgs.msg import MarkerArray

    def qos(depth, latched=False):
        return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
                          history=HistoryPolicy.KEEP_LAST)

    def on_markers(a):
        out({"k": "markers", "markers": [
            {"ns": m.ns, "id": m.id, "type": m.type, "action": m.action, "frame": m.header.frame_id,
             "pos": xyz(m.pose.position),
             "quat": [m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w],
             "scale": xyz(m.scale), "rgba": [m.color.r, m.color.g, m.color.b, m.color.a],
             "points": [xyz(p) for p in m.points], "text": m.text}
            for m in a.markers]})

    def on_scene(s):
        out({"k": "scene", "objects": [
            {"id": o.id, "kind": o.kind, "color": o.color, "pos": xyz(o.pose.position),
             "size": xyz(o.size), "quat": [o.pose.orientation.z, o.pose.orientation.w]}
            for o in s.objects]})

    def on_plan(m):
        out({"k": "plan", "id": m.task_id,
             "subgoals": [[s.action_type] + xyz(s.position) + [s.tolerance]
                          for s in m.subgoals]})

    def on_status(m):
        out({"k": "s", "id": m.task_id, "state": m.state})

    node.create_subscription(MarkerArray, "/cell_markers", on_markers, qos(1, latched=True))
    node.create_subscription(Scene, "/scene", on_scene, qos(1, latched=True))
    node.create_subscription(SubgoalArray, "/subgoals", on_plan, qos(10))
    node.create_subscription(TaskStatus, "/task_status", on_status, qos(100, latched=True))
    instruction_pub = node.create_publisher(String, "/instruction", qos(10))

    executor = SingleThreadedExecutor()
    executor.add_node(node)
    threading.Thread(target=executor.spin, daemon=True).start()
    out({"k": "ready"})
    for line in sys.stdin:
        line = line.strip()
        if not line:
            continue
        req = json.loads(line)
        if "instruction" in req:
            instruction_pub.publish(String(data=req["instruction"]))
        out({"k": "sent"})


if __name__ == "__main__":
    main()
