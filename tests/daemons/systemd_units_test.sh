#!/usr/bin/env bash
# Checks systemd/ratemd@.service and systemd/ratem.target with
# `systemd-analyze verify`, as the instance ratemd@laser.service.
#   usage: systemd_units_test.sh SOURCE_DIR BINARY_DIR
# verify requires ExecStart's program to exist, so the unit is checked as a
# copy whose ExecStart points at the built BINARY_DIR/daemons/ratemd (or at
# `true` when that is not built; the program itself is not what is tested).
# verify exits 0 on unknown keys and bad values, so any message naming one of
# the two units is a failure too. Exit 0: pass; 1: fail; 77: skip.
set -u

source_dir=${1:?usage: systemd_units_test.sh SOURCE_DIR BINARY_DIR}
binary_dir=${2:?usage: systemd_units_test.sh SOURCE_DIR BINARY_DIR}

if ! command -v systemd-analyze >/dev/null 2>&1; then
  echo "SKIP: systemd-analyze not installed"
  exit 77
fi

program="$binary_dir/daemons/ratemd"
if [ ! -x "$program" ]; then
  program=$(type -P true)
  echo "note: $binary_dir/daemons/ratemd is not built; ExecStart checked with $program"
fi

dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cp "$source_dir/systemd/ratem.target" "$dir/ratem.target"
sed "s|^ExecStart=/usr/local/bin/ratemd |ExecStart=$program |" \
  "$source_dir/systemd/ratemd@.service" >"$dir/ratemd@laser.service"
if ! grep -q "^ExecStart=$program " "$dir/ratemd@laser.service"; then
  echo "FAIL: ratemd@.service has no line 'ExecStart=/usr/local/bin/ratemd ...'"
  exit 1
fi

output=$(cd "$dir" && SYSTEMD_LOG_LEVEL=warning systemd-analyze verify --man=no \
  "$dir/ratemd@laser.service" "$dir/ratem.target" 2>&1)
status=$?
if [ $status -ne 0 ] || grep -qE 'ratemd@laser\.service|ratem\.target' <<<"$output"; then
  echo "FAIL: systemd-analyze verify exited $status:"
  echo "$output"
  exit 1
fi
echo "PASS: systemd-analyze verify ratemd@laser.service ratem.target"
exit 0
