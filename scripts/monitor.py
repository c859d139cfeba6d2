#!/usr/bin/env python3
"""Follow a running arm_planner graph from any machine with rclpy: prints every
/task_status change and, once a second, the arm's joints and speed from /joint_states.

  source .venv/arm_planner_env.sh && python3 scripts/monitor.py [--seconds N] [--task-id T]

Exits after --seconds (default: never), or with --until-done when the followed task
(the first one seen, or --task-id) ends; exit code 0 if it SUCCEEDED.
"""
import argparse
import math
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy

STATES = {0: "PLANNING", 1: "EXECUTING", 2: "SUCCEEDED", 3: "FAILED", 4: "CANCELLED"}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=0.0, help="stop after this long (0: never)")
    ap.add_argument("--task-id", default="")
    ap.add_argument("--until-done", action="store_true")
    a = ap.parse_args()
    from arm_planner_msgs.msg import TaskStatus
    from sensor_msgs.msg import JointState
    rclpy.init()
    node = Node("arm_planner_monitor")
    latched = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
    state = {"task": a.task_id, "done": None, "joints": None, "last_print": 0.0}

    def on_status(m):
        if not state["task"]:
            state["task"] = m.task_id
        mark = "*" if m.task_id == state["task"] else " "
        print(f"{mark}[{STATES.get(m.state, m.state)}] {m.task_id} {m.current_subgoal + 1}/{max(m.total_subgoals, 1)}"
              f" path {m.path_length:.3f} m {m.elapsed:.1f} s: {m.message}", flush=True)
        if m.task_id == state["task"] and m.state >= 2:
            state["done"] = m.state

    def on_joints(m):
        state["joints"] = m
        now = time.monotonic()
        if now - state["last_print"] >= 1.0:
            state["last_print"] = now
            arm = [(n, p, v) for n, p, v in zip(m.name, m.position, m.velocity or [0.0] * len(m.name))
                   if n.startswith("joint")]
            speed = math.sqrt(sum(v * v for _, _, v in arm))
            q = " ".join(f"{p:+.3f}" for _, p, _ in arm)
            print(f"  joints [{q}] rad, |q̇| {speed:.3f} rad/s", flush=True)

    node.create_subscription(TaskStatus, "/task_status", on_status, latched)
    node.create_subscription(JointState, "/joint_states", on_joints, 10)
    end = time.monotonic() + a.seconds if a.seconds > 0 else math.inf
    try:
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
            if a.until_done and state["done"] is not None:
                break
    except KeyboardInterrupt:
        pass
    node.destroy_node()
    rclpy.shutdown()
    if a.until_done:
        sys.exit(0 if state["done"] == 2 else 1)


if __name__ == "__main__":
    main()
