# Source this file: `source scripts/env.sh` (bash or zsh).
# Puts the venv and the built workspace on PATH/PYTHONPATH and keeps DDS on this machine.
_TRT_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]:-${(%):-%x}}")/.." && pwd)"
export TRT_ROOT="$_TRT_ROOT"
_TRT_VENV="$_TRT_ROOT/.venv"

if [ ! -x "$_TRT_VENV/bin/python" ]; then
    echo "env.sh: $_TRT_VENV missing; run scripts/setup first" >&2
    return 1 2>/dev/null || exit 1
fi

if [ -f /opt/ros/jazzy/setup.bash ] && [ -z "${AMENT_PREFIX_PATH:-}" ]; then
    case $- in *u*) _trt_nounset=1; set +u ;; *) _trt_nounset= ;; esac
    # shellcheck disable=SC1091
    source /opt/ros/jazzy/setup.bash
    [ -n "$_trt_nounset" ] && set -u
    unset _trt_nounset
fi

export VIRTUAL_ENV="$_TRT_VENV"
case ":$PATH:" in *":$_TRT_VENV/bin:"*) ;; *) export PATH="$_TRT_VENV/bin:$PATH" ;; esac

if ! command -v ros2 >/dev/null 2>&1 || [ "$(command -v ros2)" = "$_TRT_ROOT/scripts/bin/ros2" ]; then
    # No ros2cli (wheel install): a small stand-in for `ros2 run` and `ros2 bag info`.
    case ":$PATH:" in *":$_TRT_ROOT/scripts/bin:"*) ;; *) export PATH="$_TRT_ROOT/scripts/bin:$PATH" ;; esac
fi

if [ ! -f /opt/ros/jazzy/setup.bash ]; then
    # Wheel-based ROS 2: the venv prefix is the underlay (its share/ holds the ament index).
    export AMENT_PREFIX_PATH="$_TRT_VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
    export CMAKE_PREFIX_PATH="$_TRT_VENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
    export ROS_DISTRO=jazzy
    export ROS_VERSION=2
    export ROS_PYTHON_VERSION=3
fi

# DDS stays on loopback. One ROS domain per checkout: derived from this checkout's path (the
# same in every shell, so nodes started from two terminals of one checkout see each other;
# another checkout gets its own), in 1..99 (the tests use 100..232, tests/domains.py). A
# ROS_DOMAIN_ID you exported yourself wins; one this file set for another checkout does not.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
_trt_domain=$(( $(printf '%s' "$_TRT_ROOT" | cksum | cut -d' ' -f1) % 99 + 1 ))
if [ -z "${ROS_DOMAIN_ID:-}" ] || [ "${ROS_DOMAIN_ID}" = "${TRT_CHECKOUT_DOMAIN_ID:-}" ]; then
    export ROS_DOMAIN_ID="$_trt_domain"
    export TRT_CHECKOUT_DOMAIN_ID="$_trt_domain"
fi
unset _trt_domain
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"

# The built workspace overlay (colcon's local_setup.sh adds its prefixes, PATH and PYTHONPATH).
if [ -z "${TRT_ENV_NO_WORKSPACE:-}" ] && [ -f "$_TRT_ROOT/ros2_ws/install/local_setup.sh" ]; then
    # colcon's scripts read unset variables: relax `set -u` while they run, then restore it.
    case $- in *u*) _trt_nounset=1; set +u ;; *) _trt_nounset= ;; esac
    # shellcheck disable=SC1091
    COLCON_CURRENT_PREFIX="$_TRT_ROOT/ros2_ws/install" \
        . "$_TRT_ROOT/ros2_ws/install/local_setup.sh"
    [ -n "$_trt_nounset" ] && set -u
    unset _trt_nounset
    # The nodes' executables (install/<pkg>/lib/<pkg>/, where `ros2 run` looks) go first, as a
    # sourced overlay's would: `bridge` must be ours, not iproute2's /usr/sbin/bridge.
    for _p in "$_TRT_ROOT"/ros2_ws/install/*/lib/*; do
        [ -d "$_p" ] && case ":$PATH:" in *":$_p:"*) ;; *) PATH="$_p:$PATH" ;; esac
    done
    export PATH
    unset _p
fi
unset _TRT_VENV _TRT_ROOT
