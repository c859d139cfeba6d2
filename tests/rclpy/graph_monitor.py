#!/usr/bin/env python3
"""rclpy side of the fault, bad-input and flood tests: watches the running graph from outside
and streams what it sees, one JSON object per line on stdout, stamped with the wall clock
(time.time(), the clock the test uses for when it killed a process):

  {"k": "j", "t": T, "v": max |joint velocity|, "q": [arm joints]}   every /joint_states
  {"k": "s", "t": T, "id": task, "state": n, "msg": text}             every /task_status
  {"k": "c", "t": T, "ok": bool, "v": max |velocity|, "n": names}     every /joint_velocity_cmd
  {"k": "g", "t": T, "id": task, "n": count}                          every /subgoals

and publishes what the test writes on its stdin, one JSON object per line:

  {"instruction": "text"}                                 one /instruction
  {"flood": ["text", ...], "rate": 200}                   many, at that rate (Hz)
  {"subgoals": {"task_id": T, "subgoals": [[action, x, y, z, tol, speed], ...]}}
  {"joint_velocity": {"name": [...], "velocity": [...]}}
  {"task_status": {"task_id": T, "state": n, "message": text}}

It prints {"k": "ready"} once its subscriptions and publishers exist, and {"k": "sent", ...}
after each request.
"""
import json
import math
import sys
import threading
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy

ARM = [f"joint{i}" for i in range(1, 7)]
lock = threading.Lock()


def out(obj):
    with lock:
        sys.stdout.write(json.dumps(obj) + "\n")
        sys.stdout.flush()


def main():
    rclpy.init()
    node = Node("graph_monitor")
    from arm_planner_msgs.msg import JointVelocity, Subgoal, SubgoalArray, TaskStatus
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    def qos(depth, latched=False):
        return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
                          history=HistoryPolicy.KEEP_LAST)

    def on_joints(m):
        named = dict(zip(m.name, zip(m.position, m.velocity or [0.0] * len(m.position))))
        arm = [named.get(n, (math.nan, math.nan)) for n in ARM]
        v = max(abs(x[1]) for x in arm)
        out({"k": "j", "t": time.time(), "v": v, "q": [x[0] for x in arm]})

    def on_status(m):
        out({"k": "s", "t": time.time(), "id": m.task_id, "state": m.state, "msg": m.message,
             "i": m.current_subgoal, "total": m.total_subgoals})

    def on_command(m):
        v = list(m.velocity)
        ok = len(v) == len(m.name) == 6 and all(math.isfinite(x) for x in v)
        out({"k": "c", "t": time.time(), "ok": ok,
             "v": max((abs(x) for x in v), default=0.0) if ok else None, "n": list(m.name)})

    def on_subgoals(m):
        out({"k": "g", "t": time.time(), "id": m.task_id, "n": len(m.subgoals)})

    node.create_subscription(JointState, "/joint_states", on_joints, qos(50))
    node.create_subscription(TaskStatus, "/task_status", on_status, qos(1000, latched=True))
    node.create_subscription(JointVelocity, "/joint_velocity_cmd", on_command, qos(100))
    node.create_subscription(SubgoalArray, "/subgoals", on_subgoals, qos(100))
    # Deep enough that a flood is never dropped on this side.
    instruction_pub = node.create_publisher(String, "/instruction", qos(1000))
    subgoal_pub = node.create_publisher(SubgoalArray, "/subgoals", qos(10))
    command_pub = node.create_publisher(JointVelocity, "/joint_velocity_cmd", qos(10))
    status_pub = node.create_publisher(TaskStatus, "/task_status", qos(10, latched=True))

    executor = SingleThreadedExecutor()
    executor.add_node(node)
    threading.Thread(target=executor.spin, daemon=True).start()
    out({"k": "ready", "t": time.time()})

    for line in sys.stdin:
        line = line.strip()
        if not line:
            continue
        req = json.loads(line)
        if "instruction" in req:
            instruction_pub.publish(String(data=req["instruction"]))
            out({"k": "sent", "t": time.time(), "n": 1})
        elif "flood" in req:
            period = 1.0 / float(req.get("rate", 200.0))
            start = time.time()
            for i, text in enumerate(req["flood"]):
                instruction_pub.publish(String(data=text))
                delay = start + (i + 1) * period - time.time()
                if delay > 0:
                    time.sleep(delay)
            out({"k": "sent", "t": time.time(), "n": len(req["flood"])})
        elif "subgoals" in req:
            spec = req["subgoals"]
            msg = SubgoalArray()
            msg.header.frame_id = "base_link"
            msg.task_id = spec["task_id"]
            msg.instruction = "from an outside rclpy script"
            msg.planner = "graph_monitor"
            for action, x, y, z, tol, speed in spec["subgoals"]:
                s = Subgoal()
                s.action_type = action
                s.target_description = "outside target"
                s.position.x, s.position.y, s.position.z = float(x), float(y), float(z)
                s.tolerance, s.speed_scale = float(tol), float(speed)
                msg.subgoals.append(s)
            subgoal_pub.publish(msg)
            out({"k": "sent", "t": time.time(), "n": 1})
        elif "task_status" in req:
            spec = req["task_status"]
            msg = TaskStatus()
            msg.task_id, msg.state, msg.message = spec["task_id"], int(spec["state"]), spec["message"]
            status_pub.publish(msg)
            out({"k": "sent", "t": time.time(), "n": 1})
        elif "joint_velocity" in req:
            spec = req["joint_velocity"]
            msg = JointVelocity()
            msg.name = spec["name"]
            msg.velocity = [float(v) for v in spec["velocity"]]
            command_pub.publish(msg)
            out({"k": "sent", "t": time.time(), "n": 1})
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
