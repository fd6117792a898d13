#!/usr/bin/env bash
# The tests marked `slurm`, against a one-node SLURM cluster started for them (.ci/slurm_up.sh).
# A set-up failure (not root, no apt, daemons that do not start) only makes those tests skip
# with the reason printed; the daemons started are stopped by pid whatever the outcome; a
# failing slurm test fails this script. Run from the repository root after the venv is made.
set -uo pipefail
cd "$(dirname "$0")/.."
state=$(mktemp -d /tmp/pfdem-slurm.XXXXXX)
trap 'bash .ci/slurm_down.sh "$state"' EXIT
t0=$(date +%s)
if bash .ci/slurm_up.sh "$state"; then
    export SLURM_CONF="$state/slurm.conf"
else
    echo "slurm tests will skip: $(cat "$state/unavailable" 2> /dev/null || echo 'set-up failed')"
fi
t1=$(date +%s)
PFDEM_SLURM_STATE="$state" .venv/bin/python -m pytest -m slurm tests/slurm -rs
status=$?
t2=$(date +%s)
echo "slurm part: set-up $((t1 - t0)) s, tests $((t2 - t1)) s"
exit $status
