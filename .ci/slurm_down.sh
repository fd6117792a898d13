#!/usr/bin/env bash
# Stop the daemons that .ci/slurm_up.sh started, by the pids it recorded (never by name).
#   bash .ci/slurm_down.sh [STATE_DIR]   # default /tmp/pfdem-slurm
set -uo pipefail
state="${1:-/tmp/pfdem-slurm}"
[ -d "$state" ] || exit 0
if [ -f "$state/env" ] && command -v scancel > /dev/null; then
    # shellcheck disable=SC1091
    . "$state/env"
    scancel --full --quiet --user="$(id -un)" 2> /dev/null || true
fi
for daemon in slurmd slurmctld munged; do
    pidfile="$state/$daemon.pid"
    [ -f "$pidfile" ] || continue
    pid=$(cat "$pidfile")
    if kill -0 "$pid" 2> /dev/null; then
        kill -TERM "$pid" 2> /dev/null
        for _ in $(seq 50); do kill -0 "$pid" 2> /dev/null || break; sleep 0.1; done
        kill -0 "$pid" 2> /dev/null && kill -KILL "$pid" 2> /dev/null
    fi
    rm -f "$pidfile"
done
rm -f "$state/env"
echo "slurm_down: daemons stopped"
