# TRT stack on the official ROS 2 Jazzy image (Ubuntu 24.04, Python 3.12).
#
#   docker build -f docker/Dockerfile -t trt:jazzy .      # from the repository root
#   docker run --rm -v "$PWD:/data" trt:jazzy             # one 10 s `trt fly attitude`: ./runs/
#
# Layers, least often changed first: system packages and the user; the dependency declarations
# alone (each package.xml, requirements.txt) with rosdep and pip; then the source and
# scripts/setup (colcon build, numba cache). An edit to the code rebuilds only the last two.
# The image has not been built on the machine this was written on (no Docker engine there):
# see docker/README.md.
FROM ros:jazzy

SHELL ["/bin/bash", "-o", "pipefail", "-c"]
# ROS_DOMAIN_ID is deliberately not set here: it comes from `docker run -e ROS_DOMAIN_ID=N`.
# PIP_CONSTRAINT keeps NumPy below 2 for every pip run (docker/constraints.txt says why).
ENV DEBIAN_FRONTEND=noninteractive \
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_CONSTRAINT=/trt/docker/constraints.txt

# The venv scripts/setup makes, headers for the trt_msgs Python bindings, the MCAP storage
# plugin for `ros2 bag`.
RUN apt-get update \
    && apt-get install -y --no-install-recommends \
        python3-venv python3-dev ros-jazzy-rosbag2-storage-mcap \
    && rm -rf /var/lib/apt/lists/*

# A user of its own owns the workspace (colcon writes ros2_ws/build, install and log, numba
# its cache beside the sources) and /data.
# Ubuntu's images have a user `ubuntu` with uid 1000: it gives way to `trt`.
ARG TRT_UID=1000
RUN if getent passwd "$TRT_UID" >/dev/null; then \
        userdel -r "$(getent passwd "$TRT_UID" | cut -d: -f1)"; \
    fi \
    && useradd --create-home --uid "$TRT_UID" --shell /bin/bash trt \
    && mkdir -p /trt/ros2_ws/src /data \
    && chown -R trt:trt /trt /data
WORKDIR /trt

# ---- dependency layers: the declarations only, so a code edit does not invalidate them
# (every COPY --chown=trt: what it creates is where colcon and numba write)
COPY --chown=trt:trt ros2_ws/src/trt_common/package.xml ros2_ws/src/trt_common/
COPY --chown=trt:trt ros2_ws/src/trt_msgs/package.xml ros2_ws/src/trt_msgs/
COPY --chown=trt:trt ros2_ws/src/trt_sim/package.xml ros2_ws/src/trt_sim/
COPY --chown=trt:trt ros2_ws/src/trt_control/package.xml ros2_ws/src/trt_control/
COPY --chown=trt:trt ros2_ws/src/trt_bridge/package.xml ros2_ws/src/trt_bridge/
COPY --chown=trt:trt ros2_ws/src/trt_bringup/package.xml ros2_ws/src/trt_bringup/
# System packages of every package.xml (ROS packages and the python3-* keys, with apt).
RUN apt-get update \
    && rosdep update --rosdistro jazzy \
    && rosdep install --from-paths ros2_ws/src --ignore-src --rosdistro jazzy -y \
    && rm -rf /var/lib/apt/lists/*

USER trt
COPY --chown=trt:trt requirements.txt ./
COPY --chown=trt:trt docker/constraints.txt docker/
# The venv as scripts/setup makes it with /opt/ros/jazzy (system packages visible), and what
# requirements.txt adds to them: the pip-only packages and newer versions where apt's are older
# (docs/PACKAGING.md). scripts/setup later finds all of it installed.
RUN python3 -m venv --system-site-packages .venv \
    && .venv/bin/python -m pip install -q --upgrade pip \
    && .venv/bin/python -m pip install -q colcon-common-extensions -r requirements.txt

# ---- the source (.dockerignore keeps a checkout's .venv and build trees out of it)
COPY --chown=trt:trt . /trt
# colcon build against /opt/ros/jazzy and the numba cache. TRT_SKIP_APT: the firmware
# toolchain and the browser of the report test are not in the image (scripts/setup skips the
# firmware build without avr-gcc).
RUN source /opt/ros/jazzy/setup.bash && TRT_SKIP_APT=1 scripts/setup

# Runs go to /data (mount a directory there): `trt fly` writes runs/<scenario>-<time>/.
VOLUME ["/data"]
WORKDIR /data
ENTRYPOINT ["/trt/docker/entrypoint.sh"]
# One bounded flight, then the container exits (status 1 if the run was not complete).
CMD ["trt", "fly", "attitude", "--duration", "10"]
