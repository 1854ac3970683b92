#!/usr/bin/env bash
# A local PostgreSQL for the RDB-storage sweep test; prints the URL on success.
set -euo pipefail
if ! command -v pg_ctlcluster >/dev/null; then
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q postgresql >/dev/null 2>&1 \
    || { apt-get update -q >/dev/null 2>&1 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q postgresql >/dev/null 2>&1; }
fi
version=$(ls /usr/lib/postgresql | sort -n | tail -n 1)
# pg_ctlcluster may print (e.g. "Removed stale pid file."): keep stdout for the URL alone
pg_lsclusters -h | grep -q online || pg_ctlcluster "$version" main start >&2
su postgres -c "psql -q -tc \"SELECT 1 FROM pg_roles WHERE rolname='stepwise'\" | grep -q 1 || psql -q -c 'CREATE USER stepwise'" >/dev/null
su postgres -c "psql -q -c \"ALTER USER stepwise WITH PASSWORD 'stepwise'\"" >/dev/null
su postgres -c "psql -q -c 'DROP DATABASE IF EXISTS stepwise_ci' -c 'CREATE DATABASE stepwise_ci OWNER stepwise'" >/dev/null 2>&1
echo "postgresql://stepwise:stepwise@localhost/stepwise_ci"
