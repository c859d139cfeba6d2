#!/usr/bin/env bash
# One-time, idempotent set-up of everything arm_planner needs on a Debian machine with
# Rust and CPython 3.11: apt packages, a project-local venv (.venv) with ROS 2 Jazzy
# wheels and a lean CPU PyTorch for tch, and arm_planner_msgs built for rclpy with colcon
# (into .ros/install). Each stage leaves a stamp holding the hash of its inputs, so a
# second run only checks stamps and takes seconds.
#
#   scripts/setup.sh          everything (what scripts/test.sh runs)
#   scripts/setup.sh --demo   only what building and running the demo needs: the ROS 2 wheels
#                             (their .msg files generate the Rust types) and libtorch;
#                             scripts/demo.sh runs the full set-up after the demo (the check
#                             tools, the colcon build of the messages for rclpy; cargo-fuzz
#                             only for the test command).
#
# Environment:
#   ARM_PLANNER_VENV    venv folder (default: <repo>/.venv)
#   ARM_PLANNER_TORCH   "lean" (default: CPU libtorch, ~1.2 GB) or "full" (pip's torch with CUDA)
#   ARM_PLANNER_PYTHON  interpreter used to create the venv (default: python3, must be 3.11)
#   ARM_PLANNER_SKIP_FUZZ=1  do not install cargo-fuzz (only scripts/fuzz.sh needs it)
set -euo pipefail

demo_only=0
case "${1:-}" in
  "") ;;
  --demo) demo_only=1 ;;
  *)
    echo "setup: unknown argument '$1' (usage: scripts/setup.sh [--demo])" >&2
    exit 2
    ;;
esac
repo=$(cd "$(dirname "$0")/.." && pwd)
venv=${ARM_PLANNER_VENV:-$repo/.venv}
torch_flavour=${ARM_PLANNER_TORCH:-lean}
python=${ARM_PLANNER_PYTHON:-python3}
ros_ws=$repo/.ros
stamps=$venv/.arm_planner_stamps

TORCH_VERSION=2.13.0
CUDA_RUNTIME_VERSION=13.0.96
CUDA_CUPTI_VERSION=13.0.85
# cmake: the colcon build of arm_planner_msgs; libssl-dev, pkg-config: rustdds' DDS Security
# (openssl-sys); openssl: scripts/keystore.sh.
APT_PACKAGES=(cmake=3.25.1-1 libssl-dev=3.0.19-1~deb12u2 pkg-config=1.8.1-1 openssl=3.0.19-1~deb12u2)

log() { printf '[setup] %s\n' "$*" >&2; }

# stamp_ok NAME INPUT-HASH: true when the stage already ran with these inputs.
stamp_ok() { [ -f "$stamps/$1" ] && [ "$(cat "$stamps/$1")" = "$2" ]; }
stamp_set() { mkdir -p "$stamps"; printf '%s' "$2" >"$stamps/$1"; }
hash_of() { cat "$@" | sha256sum | cut -c1-16; }

# --- apt -------------------------------------------------------------------------------
need_apt=()
for spec in "${APT_PACKAGES[@]}"; do
  name=${spec%%=*}
  want=${spec#*=}
  have=$(dpkg-query -W -f='${Version}' "$name" 2>/dev/null || true)
  [ "$have" = "$want" ] || need_apt+=("$spec")
done
if [ ${#need_apt[@]} -gt 0 ]; then
  log "apt-get install ${need_apt[*]}"
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq "${need_apt[@]}" >/dev/null
fi

# --- venv ------------------------------------------------------------------------------
if [ ! -x "$venv/bin/python" ]; then
  ver=$("$python" -c 'import sys; print("%d.%d" % sys.version_info[:2])') || {
    echo "setup: cannot run $python to make the venv (set ARM_PLANNER_PYTHON to a CPython 3.11)" >&2
    exit 1
  }
  if [ "$ver" != "3.11" ]; then
    echo "setup: the ROS 2 Jazzy wheels are built for CPython 3.11; $python is $ver (set ARM_PLANNER_PYTHON)" >&2
    exit 1
  fi
  log "creating venv $venv"
  "$python" -m venv "$venv"
fi
pip=("$venv/bin/pip" install -q --progress-bar off --disable-pip-version-check -c "$repo/scripts/constraints.txt")

ros_hash=$(hash_of "$repo/scripts/requirements-ros.txt" "$repo/scripts/constraints.txt")
if ! stamp_ok ros-wheels "$ros_hash"; then
  log "installing ROS 2 Jazzy wheels (rclpy, messages, rmw_fastrtps_cpp, ament, rosidl, colcon)"
  "${pip[@]}" -r "$repo/scripts/requirements-ros.txt"
  # The wheels' cmake exports point at the build host's interpreter; point them at ours.
  py_inc=$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
  site=$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
  # (grep finds nothing once rewritten: not an error on a re-run.)
  { grep -rl --include='*.cmake' '/opt/python/cp311-cp311' "$venv/share" 2>/dev/null || true; } |
    while read -r f; do
      sed -i -e "s#/opt/python/cp311-cp311/include/python3.11#$py_inc#g" \
        -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages#$site#g" "$f"
    done
  stamp_set ros-wheels "$ros_hash"
fi

torch_hash=$(printf '%s %s %s %s' "$torch_flavour" "$TORCH_VERSION" "$CUDA_RUNTIME_VERSION" "$CUDA_CUPTI_VERSION" | sha256sum | cut -c1-16)
if ! stamp_ok torch "$torch_hash"; then
  case "$torch_flavour" in
    lean)
      log "installing lean CPU PyTorch $TORCH_VERSION for tch (~1.2 GB, a few minutes)"
      # --no-deps: libtorch and the two CUDA stubs it links against, without cuDNN & co.
      "${pip[@]}" --no-deps "torch==$TORCH_VERSION" "nvidia-cuda-runtime==$CUDA_RUNTIME_VERSION" \
        "nvidia-cuda-cupti==$CUDA_CUPTI_VERSION"
      ;;
    full)
      log "installing full PyTorch $TORCH_VERSION (CUDA included, ~4.7 GB)"
      "${pip[@]}" "torch==$TORCH_VERSION"
      ;;
    *)
      echo "setup: ARM_PLANNER_TORCH must be lean or full, not '$torch_flavour'" >&2
      exit 1
      ;;
  esac
  stamp_set torch "$torch_hash"
fi

# --- check tools: docker/ linters, an MCAP reader ------------------------------------------
tools_hash=$(hash_of "$repo/scripts/requirements-tools.txt")
if [ "$demo_only" = 0 ] && ! stamp_ok tools "$tools_hash"; then
  log "installing the check tools (hadolint, check-jsonschema, mcap)"
  # --no-deps: the file pins every package (and pip would otherwise re-judge the lean torch).
  "$venv/bin/pip" install -q --progress-bar off --disable-pip-version-check --no-deps -r "$repo/scripts/requirements-tools.txt"
  stamp_set tools "$tools_hash"
fi

# --- cargo-fuzz, for scripts/fuzz.sh ------------------------------------------------------
# (ARM_PLANNER_SKIP_FUZZ=1 skips it where nothing is fuzzed, e.g. the Docker image.)
CARGO_FUZZ_VERSION=0.13.1
if [ "$demo_only" = 0 ] && [ "${ARM_PLANNER_SKIP_FUZZ:-0}" != 1 ] \
  && [ "$(cargo fuzz --version 2>/dev/null)" != "cargo-fuzz $CARGO_FUZZ_VERSION" ]; then
  log "installing cargo-fuzz $CARGO_FUZZ_VERSION (a few minutes)"
  cargo install -q cargo-fuzz --version "$CARGO_FUZZ_VERSION" --locked
fi

# --- arm_planner_msgs for rclpy ---------------------------------------------------------
msgs_hash=$(hash_of "$repo"/msgs/package.xml "$repo"/msgs/CMakeLists.txt "$repo"/msgs/msg/*.msg "$repo"/msgs/action/*.action | cut -c1-16)
msgs_hash="$msgs_hash-$ros_hash"
if [ "$demo_only" = 0 ] && { ! stamp_ok msgs "$msgs_hash" || [ ! -f "$ros_ws/install/setup.bash" ]; }; then
  log "building arm_planner_msgs for rclpy with colcon"
  rm -rf "$ros_ws/build" "$ros_ws/install"
  mkdir -p "$ros_ws"
  (
    export PATH="$venv/bin:$PATH"
    export AMENT_PREFIX_PATH="$venv" CMAKE_PREFIX_PATH="$venv"
    export PYTHONNOUSERSITE=1
    cd "$ros_ws"
    colcon --log-base "$ros_ws/log" build --base-paths "$repo/msgs" \
      --build-base "$ros_ws/build" --install-base "$ros_ws/install" \
      --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$venv/bin/python" \
      >"$ros_ws/colcon.log" 2>&1 || {
      tail -40 "$ros_ws/colcon.log" >&2
      echo "setup: colcon build of arm_planner_msgs failed (full log: $ros_ws/colcon.log)" >&2
      exit 1
    }
  )
  stamp_set msgs "$msgs_hash"
fi

# --- the environment scripts and tests source ---------------------------------------------
torch_dir=$("$venv/bin/python" -c 'import sysconfig, os; print(os.path.join(sysconfig.get_paths()["purelib"], "torch"))')
cat >"$venv/arm_planner_env.sh" <<EOF
# Generated by scripts/setup.sh: source it to use rclpy with arm_planner_msgs.
set +u
export VIRTUAL_ENV="$venv"
export PATH="$venv/bin:\$PATH"
export AMENT_PREFIX_PATH="$ros_ws/install/arm_planner_msgs:$venv\${AMENT_PREFIX_PATH:+:\$AMENT_PREFIX_PATH}"
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
export ROS_DISTRO=jazzy
export PYTHONPATH="$ros_ws/install/arm_planner_msgs/lib/python3.11/site-packages\${PYTHONPATH:+:\$PYTHONPATH}"
export LD_LIBRARY_PATH="$ros_ws/install/arm_planner_msgs/lib:$venv/lib\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}"
export LIBTORCH="$torch_dir"
export LIBTORCH_CXX11_ABI=1
EOF
if [ "$demo_only" = 1 ]; then
  log "ready for the demo: venv $venv (scripts/setup.sh without --demo adds what the tests use)"
else
  log "ready: venv $venv, messages in $ros_ws/install"
fi
