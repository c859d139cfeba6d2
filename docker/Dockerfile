# arm_planner's nodes in one image: sim_node, rl_planner, task_planner, the launcher and
# the tools (instruct, record, experiment), with the venv that holds libtorch (tch links
# it at run time) and the ROS 2 Jazzy wheels for rclpy scripts.
#
#   docker build -f docker/Dockerfile -t arm_planner .
#
# Build and run stages share one path (/opt/arm_planner): the binaries find libtorch
# through the RUNPATH baked in at build time.

FROM rust:1.89-bookworm AS build
# python3.11 is bookworm's python3: the ROS 2 Jazzy wheels are cp311.
RUN apt-get update \
    && apt-get install -y --no-install-recommends python3=3.11.2-1+b1 python3-venv=3.11.2-1+b1 \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /opt/arm_planner
COPY . .
# The project's own set-up (venv, lean CPU libtorch, arm_planner_msgs for rclpy), then
# every binary.
RUN ARM_PLANNER_SKIP_FUZZ=1 bash scripts/setup.sh \
    && cargo build --release --locked --workspace --bins \
    && mkdir -p /opt/arm_planner/bin \
    && find target/release -maxdepth 1 -type f -executable -exec cp {} /opt/arm_planner/bin/ \;

FROM debian:bookworm-slim AS run
RUN apt-get update \
    && apt-get install -y --no-install-recommends python3=3.11.2-1+b1 libgomp1=12.2.0-14+deb12u1 libssl3=3.0.19-1~deb12u2 ca-certificates=20230311+deb12u1 fonts-dejavu-core=2.37-6 \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /opt/arm_planner
COPY --from=build /opt/arm_planner/bin /opt/arm_planner/bin
COPY --from=build /opt/arm_planner/.venv /opt/arm_planner/.venv
COPY --from=build /opt/arm_planner/.ros /opt/arm_planner/.ros
COPY --from=build /opt/arm_planner/assets /opt/arm_planner/assets
COPY --from=build /opt/arm_planner/params /opt/arm_planner/params
COPY --from=build /opt/arm_planner/scripts /opt/arm_planner/scripts
COPY --from=build /opt/arm_planner/nodes /opt/arm_planner/nodes
ENV PATH=/opt/arm_planner/bin:$PATH \
    ROS_DOMAIN_ID=0 \
    RUST_LOG=info
RUN useradd --create-home --uid 1000 arm
USER 1000:1000
# One node per container; compose picks it with `command`.
CMD ["launch", "params/launch/sim.yaml"]
