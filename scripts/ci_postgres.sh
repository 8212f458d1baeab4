#!/usr/bin/env bash
# Install PostgreSQL (from Debian's packages) for the tuning tests, and on request start a
# local server with a role and database "negotiation" (password "negotiation") on 127.0.0.1.
#
#   bash scripts/ci_postgres.sh --install-only   # what make test does: the tests start and stop
#                                                # private servers of their own
#   export NEGOTIATION_TEST_POSTGRES_URL="$(bash scripts/ci_postgres.sh)"   # a shared server
#
# Without --install-only: idempotent; installs only what is missing, creates the cluster, role
# and database only once, starts the server only if it is down, and prints the connection URL
# as its last line on stdout; everything else goes to stderr. --no-install never installs
# (the tests run it so, and fail if PostgreSQL is missing). Needs root (CI runs as root,
# without stdin).
#
# Environment: NEGOTIATION_PG_PORT (default 5432), NEGOTIATION_PG_CLUSTER (default main).
# A server killed without a shutdown leaves lock files behind; stale ones are removed.
set -euo pipefail

INSTALL=yes
START=yes
for arg in "$@"; do
  case "$arg" in
    --install-only) START=no ;;
    --no-install) INSTALL=no ;;
    *) echo "ci_postgres: unknown option '$arg'; allowed: --install-only, --no-install" >&2
       exit 2 ;;
  esac
done

PORT="${NEGOTIATION_PG_PORT:-5432}"
NAME=negotiation
PASSWORD=negotiation
CLUSTER="${NEGOTIATION_PG_CLUSTER:-main}"

log() { echo "ci_postgres: $*" >&2; }

if [ "$(id -u)" -ne 0 ]; then
  log "must run as root (it installs packages and starts the server as user postgres)"
  exit 1
fi

newest_version() { ls /usr/lib/postgresql 2>/dev/null | sort -V | tail -n 1; }

VERSION="$(newest_version)"
if [ -z "$VERSION" ] || [ ! -x "/usr/lib/postgresql/$VERSION/bin/postgres" ] \
   || ! command -v pg_ctlcluster >/dev/null; then
  if [ "$INSTALL" = no ]; then
    log "PostgreSQL is not installed and --no-install was given; install it with: bash $0 --install-only"
    exit 1
  fi
  log "installing postgresql from Debian's packages"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq >&2
  apt-get install -y -qq postgresql >&2 </dev/null
  VERSION="$(newest_version)"
fi
log "PostgreSQL $VERSION"
if [ "$START" = no ]; then
  exit 0
fi

# Field $1 of this cluster's line in pg_lsclusters (3 port, 4 status, 6 data directory);
# empty if the cluster does not exist.
cluster_field() {
  pg_lsclusters -h | awk -v v="$VERSION" -v c="$CLUSTER" -v f="$1" '$1 == v && $2 == c {print $f}'
}

if [ -z "$(cluster_field 2)" ]; then
  log "creating cluster $VERSION/$CLUSTER on port $PORT"
  pg_createcluster --port "$PORT" "$VERSION" "$CLUSTER" >&2
fi

cluster_port="$(cluster_field 3)"
if [ "$cluster_port" != "$PORT" ]; then
  log "cluster $VERSION/$CLUSTER listens on port $cluster_port, not $PORT; using $cluster_port"
  PORT="$cluster_port"
fi

# A server killed without shutting down (a session's processes end before CI runs) leaves
# its lock files behind. Once process IDs are reused, PostgreSQL takes such a lock for a
# live server ("lock file ... already exists") and refuses to start. A lock is stale when
# its first line is not the ID of a running postgres process.
is_postgres_pid() { [ -n "$1" ] && [ "$(cat "/proc/$1/comm" 2>/dev/null)" = "postgres" ]; }

# Removes the lock file $1 (and the socket $2, if given) when the lock is stale.
remove_stale_lock() {
  local lock="$1" socket="${2:-}" pid
  [ -f "$lock" ] || return 0
  pid="$(head -n 1 "$lock")"
  if ! is_postgres_pid "$pid"; then
    log "removing stale lock $lock (process $pid is not a running postgres)"
    rm -f "$lock" ${socket:+"$socket"}
  fi
}

status="$(cluster_field 4)"
if [ "$status" != "online" ]; then
  data_dir="$(cluster_field 6)"
  socket_dirs="$(pg_conftool -s "$VERSION" "$CLUSTER" show unix_socket_directories 2>/dev/null || true)"
  socket_dirs="${socket_dirs:-/var/run/postgresql}"
  remove_stale_lock "$data_dir/postmaster.pid"
  for dir in ${socket_dirs//,/ }; do
    remove_stale_lock "$dir/.s.PGSQL.$PORT.lock" "$dir/.s.PGSQL.$PORT"
  done
  log "starting cluster $VERSION/$CLUSTER"
  # Without systemd (containers, CI) pg_ctlcluster starts the server directly.
  pg_ctlcluster "$VERSION" "$CLUSTER" start >&2
fi

for _ in $(seq 1 60); do
  if pg_isready -q -h 127.0.0.1 -p "$PORT"; then break; fi
  sleep 0.5
done
if ! pg_isready -q -h 127.0.0.1 -p "$PORT"; then
  log "server on 127.0.0.1:$PORT did not become ready; log: /var/log/postgresql/postgresql-$VERSION-$CLUSTER.log"
  exit 1
fi

as_postgres() { runuser -u postgres -- psql -p "$PORT" -v ON_ERROR_STOP=1 -qtAX "$@"; }

if [ "$(as_postgres -c "SELECT 1 FROM pg_roles WHERE rolname = '$NAME'")" != "1" ]; then
  log "creating role $NAME"
  as_postgres -c "CREATE ROLE $NAME LOGIN PASSWORD '$PASSWORD'"
fi
if [ "$(as_postgres -c "SELECT 1 FROM pg_database WHERE datname = '$NAME'")" != "1" ]; then
  log "creating database $NAME"
  as_postgres -c "CREATE DATABASE $NAME OWNER $NAME"
fi

echo "postgresql://$NAME:$PASSWORD@127.0.0.1:$PORT/$NAME"
