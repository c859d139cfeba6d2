#!/usr/bin/env python3
"""rclpy side of the task-interface tests: an operator and an action client of the graph,
as a person or a script drives it with rclpy. Reads requests from stdin, one JSON object per
line, and reports on stdout, one JSON object per line, stamped with the wall clock
(time.time(), the monitor's clock):

  {"goal": "text", "approval": false, "plan_only": false}   send an /execute_instruction goal
        -> {"k": "goal", "gid": G, "accepted": bool}
           {"k": "fb", "gid": G, "state": n, "i": n, "total": n, "msg": s, "tool": [x, y, z], "path": m}
           {"k": "result", "gid": G, "status": n, "state": n, "task_id": s, "message": s,
            "path_length": m, "execution_time": s, "object_id": s, "object_in": s, "object_xyz": [..],
            "plan": [[action, x, y, z, tol, speed], ...]}
  {"cancel": G}                         cancel that goal
        -> {"k": "cancel", "gid": G, "t_sent": T, "return_code": n, "canceling": n}
  {"call": "/stop"}                     call a std_srvs/srv/Trigger service
        -> {"k": "call", "name": s, "t_sent": T, "success": bool, "message": s}
  {"stop_topic": true}                  publish std_msgs/msg/Empty on /stop

and everything on /plan_review and /subgoals:
           {"k": "review" | "plan", "id": task, "subgoals": [[action, x, y, z, tol, speed], ...]}

Every request is answered first with {"k": "sent", ...}; {"k": "ready"} comes once the
action server and the services are there.
"""
import json
import sys
import threading
import time

import rclpy
from rclpy.action import ActionClient
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy

lock = threading.Lock()


def out(obj):
    obj.setdefault("t", time.time())
    with lock:
        sys.stdout.write(json.dumps(obj) + "\n")
        sys.stdout.flush()


def subgoals(m):
    return [[s.action_type, s.position.x, s.position.y, s.position.z, s.tolerance, s.speed_scale]
            for s in m.subgoals]


def main():
    rclpy.init()
    node = Node("operator_client")
    from arm_planner_msgs.action import ExecuteInstruction
    from arm_planner_msgs.msg import SubgoalArray
    from std_msgs.msg import Empty
    from std_srvs.srv import Trigger

    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         history=HistoryPolicy.KEEP_LAST)
    node.create_subscription(
        SubgoalArray, "/plan_review",
        lambda m: out({"k": "review", "id": m.task_id, "subgoals": subgoals(m)}), latched)
    node.create_subscription(
        SubgoalArray, "/subgoals",
        lambda m: out({"k": "plan", "id": m.task_id, "subgoals": subgoals(m)}), 10)
    stop_pub = node.create_publisher(Empty, "/stop", 10)
    client = ActionClient(node, ExecuteInstruction, "/execute_instruction")
    services = {name: node.create_client(Trigger, name)
                for name in ("/stop", "/approve_plan", "/reject_plan")}
    handles = {}

    executor = MultiThreadedExecutor(num_threads=2)
    executor.add_node(node)

    def spin():
        try:
            executor.spin()
        except ExternalShutdownException:
            pass  # SIGTERM from the test: rclpy shut the context down

    threading.Thread(target=spin, daemon=True).start()

    if not client.wait_for_server(timeout_sec=60.0):
        out({"k": "error", "msg": "no /execute_instruction action server"})
        return 1
    for name, c in services.items():
        if not c.wait_for_service(timeout_sec=60.0):
            out({"k": "error", "msg": f"no {name} service"})
            return 1
    out({"k": "ready"})

    def send_goal(text, approval, plan_only):
        goal = ExecuteInstruction.Goal(instruction=text, require_approval=approval,
                                       plan_only=plan_only)
        gid_box = {}

        def on_feedback(fb_msg):
            f = fb_msg.feedback
            out({"k": "fb", "gid": gid_box.get("gid", ""), "task_id": f.task_id, "state": f.state,
                 "i": f.current_subgoal, "total": f.total_subgoals, "msg": f.message,
                 "tool": [f.tool_position.x, f.tool_position.y, f.tool_position.z],
                 "path": f.path_length})

        def on_result(fut, gid):
            r = fut.result()
            res = r.result
            p = res.object_pose.position
            out({"k": "result", "gid": gid, "status": r.status, "state": res.state,
                 "task_id": res.task_id, "message": res.message, "path_length": res.path_length,
                 "execution_time": res.execution_time, "object_id": res.object_id,
                 "object_in": res.object_in, "object_xyz": [p.x, p.y, p.z],
                 "plan_id": res.plan.task_id, "plan": subgoals(res.plan)})

        def on_goal(fut):
            handle = fut.result()
            gid = bytes(handle.goal_id.uuid).hex()
            gid_box["gid"] = gid
            handles[gid] = handle
            out({"k": "goal", "gid": gid, "accepted": handle.accepted})
            if handle.accepted:
                handle.get_result_async().add_done_callback(lambda f: on_result(f, gid))

        client.send_goal_async(goal, feedback_callback=on_feedback).add_done_callback(on_goal)

    def cancel(gid):
        t_sent = time.time()

        def done(fut):
            r = fut.result()
            out({"k": "cancel", "gid": gid, "t_sent": t_sent, "return_code": r.return_code,
                 "canceling": len(r.goals_canceling)})

        handles[gid].cancel_goal_async().add_done_callback(done)
        return t_sent

    def call(name):
        t_sent = time.time()

        def done(fut):
            r = fut.result()
            out({"k": "call", "name": name, "t_sent": t_sent, "success": r.success,
                 "message": r.message})

        services[name].call_async(Trigger.Request()).add_done_callback(done)
        return t_sent

    for line in sys.stdin:
        line = line.strip()
        if not line:
            continue
        req = json.loads(line)
        t = time.time()
        if "goal" in req:
            send_goal(req["goal"], bool(req.get("approval", False)),
                      bool(req.get("plan_only", False)))
        elif "cancel" in req:
            t = cancel(req["cancel"])
        elif "call" in req:
            t = call(req["call"])
        elif "stop_topic" in req:
            stop_pub.publish(Empty())
        out({"k": "sent", "t": t, "req": req})
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
