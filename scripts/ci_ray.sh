#!/usr/bin/env bash
# Start a real local Ray cluster for the tests: a head node and one worker node on 127.0.0.1,
# one CPU each (two task slots), from the project's .venv (which `make test` fills with the
# `ray` extra). Stop it again with `bash scripts/ci_ray.sh stop`.
#
#   bash scripts/ci_ray.sh start   # prints shell lines to eval: the address and the stop trap
#   bash scripts/ci_ray.sh stop    # ends the two nodes this script started (by process group)
#
# .ci/run uses:  eval "$(bash scripts/ci_ray.sh start)"
# which exports NEGOTIATION_TEST_RAY_ADDRESS=127.0.0.1:PORT and stops the cluster at exit.
# Each node runs `ray start --block` as a process group of its own, both in one new session;
# the group ids are kept in $STATE_DIR, and `stop` signals exactly those groups (never
# other Ray processes).
#
# Environment: NEGOTIATION_RAY_PORT (default 6390), NEGOTIATION_RAY_STATE
# (default /tmp/negotiation-ray), NEGOTIATION_RAY_PYTHON_ENV (default .venv).
set -euo pipefail
SELF="$(cd "$(dirname "$0")" && pwd)/$(basename "$0")"
cd "$(dirname "$0")/.."

PORT="${NEGOTIATION_RAY_PORT:-6390}"
STATE_DIR="${NEGOTIATION_RAY_STATE:-/tmp/negotiation-ray}"
VENV="${NEGOTIATION_RAY_PYTHON_ENV:-.venv}"
RAY="$VENV/bin/ray"
ADDRESS="127.0.0.1:$PORT"

log() { echo "ci_ray: $*" >&2; }

stop_nodes() {
  for node in worker head; do
    pid_file="$STATE_DIR/$node.pgid"
    [ -f "$pid_file" ] || continue
    pgid="$(cat "$pid_file")"
    if kill -0 -- "-$pgid" 2>/dev/null; then
      kill -TERM -- "-$pgid" 2>/dev/null || true
      for _ in $(seq 1 50); do kill -0 -- "-$pgid" 2>/dev/null || break; sleep 0.2; done
      kill -KILL -- "-$pgid" 2>/dev/null || true
      log "stopped the $node node (process group $pgid)"
    fi
    rm -f "$pid_file"
  done
}

start_node() {  # name, then the arguments of `ray start`; called with job control on
  local node="$1"
  shift
  "$RAY" start --block --disable-usage-stats --num-cpus=1 "$@" \
    >"$STATE_DIR/$node.log" 2>&1 </dev/null &
  echo $! >"$STATE_DIR/$node.pgid"  # a background job of its own: its pid is the pgid
}

wait_for_nodes() {
  local count="$1"
  for _ in $(seq 1 120); do
    if "$VENV/bin/python" - "$ADDRESS" "$count" >/dev/null 2>&1 <<'EOF'
import sys
import ray

ray.init(address=sys.argv[1], log_to_driver=False)
alive = [node for node in ray.nodes() if node["Alive"]]
sys.exit(0 if len(alive) >= int(sys.argv[2]) else 1)
EOF
    then
      return 0
    fi
    sleep 1
  done
  log "the cluster at $ADDRESS did not come up with $count nodes; logs in $STATE_DIR"
  tail -n 20 "$STATE_DIR"/*.log >&2 || true
  return 1
}

case "${1:-start}" in
  start)
    make install-ray >&2  # .venv with the ray extra (what `make test` installs too)
    mkdir -p "$STATE_DIR"
    stop_nodes  # a cluster this script left running (same state dir) is replaced
    # Both nodes in one new session: the kernel's autogroup scheduler then gives the whole
    # cluster one share of the CPUs, like one command with its process pool (two sessions
    # would get two shares on a busy machine and flatter Ray in `bench ray`).
    setsid --wait bash "$SELF" nodes </dev/null
    log "Ray cluster with a head and a worker node at $ADDRESS"
    echo "export NEGOTIATION_TEST_RAY_ADDRESS=$ADDRESS"
    echo "trap 'bash scripts/ci_ray.sh stop' EXIT"
    ;;
  nodes)  # internal: run by `start` as the leader of the cluster's session
    set -m  # job control: each node a process group of its own
    start_node head --head --node-ip-address=127.0.0.1 --port="$PORT" \
      --include-dashboard=false
    wait_for_nodes 1
    start_node worker --address="$ADDRESS" --node-ip-address=127.0.0.1
    wait_for_nodes 2
    ;;
  stop)
    stop_nodes
    ;;
  *)
    log "usage: bash scripts/ci_ray.sh [start|stop]"
    exit 2
    ;;
esac
