#!/usr/bin/env bash
# Install (from Debian's packages) and start a local PostgreSQL server for the tuning tests,
# with a role and database "negotiation" (password "negotiation") on 127.0.0.1.
#
# Idempotent: installs only what is missing, creates the cluster, role and database only
# once, starts the server only if it is down. Needs root (CI runs as root, without stdin).
# Prints the connection URL as its last line on stdout; everything else goes to stderr:
#
#   export NEGOTIATION_TEST_POSTGRES_URL="$(bash scripts/ci_postgres.sh)"
#
# Environment: NEGOTIATION_PG_PORT (default 5432).
set -euo pipefail

PORT="${NEGOTIATION_PG_PORT:-5432}"
NAME=negotiation
PASSWORD=negotiation
CLUSTER=main

log() { echo "ci_postgres: $*" >&2; }

if [ "$(id -u)" -ne 0 ]; then
  log "must run as root (it installs packages and starts the server as user postgres)"
  exit 1
fi

newest_version() { ls /usr/lib/postgresql 2>/dev/null | sort -V | tail -n 1; }

VERSION="$(newest_version)"
if [ -z "$VERSION" ] || [ ! -x "/usr/lib/postgresql/$VERSION/bin/postgres" ] \
   || ! command -v pg_ctlcluster >/dev/null; then
  log "installing postgresql from Debian's packages"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq >&2
  apt-get install -y -qq postgresql >&2 </dev/null
  VERSION="$(newest_version)"
fi
log "PostgreSQL $VERSION"

if ! pg_lsclusters -h | awk -v v="$VERSION" -v c="$CLUSTER" '$1 == v && $2 == c {found=1} END {exit !found}'; then
  log "creating cluster $VERSION/$CLUSTER on port $PORT"
  pg_createcluster --port "$PORT" "$VERSION" "$CLUSTER" >&2
fi

cluster_port="$(pg_lsclusters -h | awk -v v="$VERSION" -v c="$CLUSTER" '$1 == v && $2 == c {print $3}')"
if [ "$cluster_port" != "$PORT" ]; then
  log "cluster $VERSION/$CLUSTER listens on port $cluster_port, not $PORT; using $cluster_port"
  PORT="$cluster_port"
fi

status="$(pg_lsclusters -h | awk -v v="$VERSION" -v c="$CLUSTER" '$1 == v && $2 == c {print $4}')"
if [ "$status" != "online" ]; then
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
