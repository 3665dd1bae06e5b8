#!/bin/bash
# Entry point of the TRT image (docker/Dockerfile): ROS 2 Jazzy, the venv and the built
# workspace (scripts/env.sh), then the command.
#
# ROS_DOMAIN_ID is the caller's (`docker run -e ROS_DOMAIN_ID=N`). Without one (or an empty
# one) it is left unset and ROS 2 uses its default domain, 0: scripts/env.sh's fallback for a
# shell without one is derived from the checkout's path, which is the same in every container.
set -e
domain_given="${ROS_DOMAIN_ID:+yes}"
# shellcheck source=scripts/env.sh
source "$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")/../scripts/env.sh"
[ -n "$domain_given" ] || unset ROS_DOMAIN_ID
exec "$@"
