#!/usr/bin/env bash
# Installs the build into a temporary prefix (cmake --install --prefix) and
# checks the installed ratemd@.service and ratem.target with
# `systemd-analyze verify`, as the instance ratemd@laser.service: the unit must
# name the programs of the prefix it was installed to.
#   usage: systemd_units_test.sh SOURCE_DIR BINARY_DIR
# verify exits 0 on unknown keys and bad values, so any message naming one of
# the two units is a failure too. Exit 0: pass; 1: fail; 77: skip.
set -u

source_dir=${1:?usage: systemd_units_test.sh SOURCE_DIR BINARY_DIR}
binary_dir=${2:?usage: systemd_units_test.sh SOURCE_DIR BINARY_DIR}

if ! command -v systemd-analyze >/dev/null 2>&1; then
  echo "SKIP: systemd-analyze not installed"
  exit 77
fi
if [ ! -x "$binary_dir/daemons/ratemd" ]; then
  echo "FAIL: $binary_dir/daemons/ratemd is not built"
  exit 1
fi

prefix=$(mktemp -d)
trap 'rm -rf "$prefix"' EXIT
if ! cmake --install "$binary_dir" --prefix "$prefix" >"$prefix/install.log" 2>&1; then
  echo "FAIL: cmake --install --prefix $prefix:"
  cat "$prefix/install.log"
  exit 1
fi
units=$prefix/lib/systemd/system
if ! grep -q "^ExecStart=$prefix/bin/ratemd " "$units/ratemd@.service"; then
  echo "FAIL: the installed ratemd@.service does not start $prefix/bin/ratemd:"
  grep '^ExecStart=' "$units/ratemd@.service"
  exit 1
fi
if grep -n '@[A-Z_]*@' "$units/ratemd@.service"; then
  echo "FAIL: placeholders left in the installed unit"
  exit 1
fi
dir=$prefix/verify
mkdir "$dir"
cp "$units/ratem.target" "$dir/ratem.target"
cp "$units/ratemd@.service" "$dir/ratemd@laser.service"
output=$(cd "$dir" && SYSTEMD_LOG_LEVEL=warning systemd-analyze verify --man=no \
  "$dir/ratemd@laser.service" "$dir/ratem.target" 2>&1)
status=$?
if [ $status -ne 0 ] || grep -qE 'ratemd@laser\.service|ratem\.target' <<<"$output"; then
  echo "FAIL: systemd-analyze verify exited $status:"
  echo "$output"
  exit 1
fi
echo "PASS: systemd-analyze verify of the unit installed to $prefix (ratemd@laser.service, ratem.target)"
exit 0
