#!/usr/bin/env bash
# What the tests need beyond Python, from Debian's packages: PostgreSQL (the tuning test starts
# and stops a private server of its own) and the Rerun viewer's virtual display (Xvfb and a
# software Vulkan driver; the viewer test starts and stops its own Xvfb). `make test` runs this
# before the tests. Installing needs root (CI runs as root); without root nothing is installed
# and the tests that need these skip (under CI=true they fail).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "$(id -u)" -ne 0 ]; then
  echo "test_packages: not root: PostgreSQL and the viewer's display are not installed;" \
       "the tests that need them skip" >&2
  exit 0
fi
bash scripts/ci_postgres.sh --install-only
bash scripts/ci_viewer.sh
