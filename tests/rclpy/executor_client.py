#!/usr/bin/env python3
"""rclpy side of the rl_planner tests: publishes an arm_planner_msgs/SubgoalArray on
/subgoals the way task_planner (or any outside client) would, follows /task_status until
the task ends, counts /joint_velocity_cmd messages and records the TCP-relevant joint
states. Prints one JSON object on stdout.

  executor_client.py plan --task-id T --subgoal move_cart,x,y,z,tol,speed [--subgoal ...]
A sub-goal is action[,x,y,z[,tolerance[,speed_scale]]]; x, y, z may be nan.
"""
import argparse
import json
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy


def out(obj):
    print(json.dumps(obj), flush=True)


def parse_subgoal(text):
    from arm_planner_msgs.msg import Subgoal
    parts = text.split(",")
    s = Subgoal()
    s.action_type = parts[0]
    s.target_description = "test target"
    if len(parts) >= 4:
        s.position.x, s.position.y, s.position.z = (float(v) for v in parts[1:4])
    if len(parts) >= 5:
        s.tolerance = float(parts[4])
    if len(parts) >= 6:
        s.speed_scale = float(parts[5])
    return s


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=["plan"])
    ap.add_argument("--task-id", required=True)
    ap.add_argument("--subgoal", action="append", default=[])
    ap.add_argument("--timeout", type=float, default=40.0)
    ap.add_argument("--quiet-after", type=float, default=1.0,
                    help="after a refusal, keep listening this long for motion commands")
    a = ap.parse_args()
    rclpy.init()
    node = Node("executor_client")
    from arm_planner_msgs.msg import SubgoalArray, TaskStatus, JointVelocity
    from sensor_msgs.msg import JointState
    statuses = []
    commands = []
    states = []
    status_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
    node.create_subscription(TaskStatus, "/task_status", lambda m: statuses.append(m), status_qos)
    node.create_subscription(JointVelocity, "/joint_velocity_cmd",
                             lambda m: commands.append((time.monotonic(), list(m.velocity))), 10)
    node.create_subscription(JointState, "/joint_states",
                             lambda m: states.append((time.monotonic(), dict(zip(m.name, m.position)))), 10)
    pub = node.create_publisher(SubgoalArray, "/subgoals", 10)
    end = time.monotonic() + 20
    while time.monotonic() < end and (pub.get_subscription_count() == 0 or not states):
        rclpy.spin_once(node, timeout_sec=0.05)
    if pub.get_subscription_count() == 0 or not states:
        out({"error": "rl_planner or joint states not found"})
        return
    msg = SubgoalArray()
    msg.header.stamp = node.get_clock().now().to_msg()
    msg.task_id = a.task_id
    msg.instruction = "test"
    msg.planner = "executor_client"
    msg.subgoals = [parse_subgoal(s) for s in a.subgoal]
    before = states[-1][1]
    sent = time.monotonic()
    pub.publish(msg)
    final = None
    end = sent + a.timeout
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.02)
        mine = [s for s in statuses if s.task_id == a.task_id and s.state >= TaskStatus.SUCCEEDED]
        if mine:
            final = mine[0]
            break
    finished = time.monotonic()
    quiet_end = finished + a.quiet_after
    while time.monotonic() < quiet_end:
        rclpy.spin_once(node, timeout_sec=0.02)
    after = states[-1][1]
    moving_after = [v for t, v in commands if t > finished + 0.1 and any(abs(x) > 1e-9 for x in v)]
    # Arm at rest: the last joint states change less than 1 mrad over their last 0.1 s.
    recent = [d for t, d in states if t > time.monotonic() - 0.15]
    at_rest = len(recent) >= 2 and all(abs(recent[-1][j] - recent[0][j]) < 1e-3 for j in recent[0] if j.startswith("joint"))
    out({
        "final": None if final is None else {
            "state": int(final.state), "message": final.message,
            "path_length": final.path_length, "elapsed": final.elapsed,
            "current_subgoal": final.current_subgoal, "total_subgoals": final.total_subgoals,
        },
        "executing": [s.message for s in statuses if s.task_id == a.task_id and s.state == TaskStatus.EXECUTING],
        "commands": len(commands),
        "nonzero_commands": sum(1 for _, v in commands if any(abs(x) > 1e-9 for x in v)),
        "moving_commands_after_end": len(moving_after),
        "joint_change": max(abs(after[j] - before[j]) for j in before if j.startswith("joint")),
        "at_rest": at_rest,
        "seconds": finished - sent,
    })
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
