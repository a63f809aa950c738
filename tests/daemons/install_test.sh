#!/usr/bin/env bash
# cmake --install puts the programs, the systemd units and the example
# configs where the README says. Usage: install_test.sh BINARY_DIR
set -euo pipefail
build=$1
prefix=$(mktemp -d)
trap 'rm -rf "$prefix"' EXIT
cmake --install "$build" --prefix "$prefix" >/dev/null
status=0
for f in bin/ratemd bin/ratemctl bin/ratem-feed bin/ratem-sim bin/ratem-world bin/ratem-record \
         lib/systemd/system/ratemd@.service lib/systemd/system/ratem.target \
         share/ratem/config/laser.toml share/ratem/config/sonar.toml \
         share/ratem/config/external.toml share/ratem/config/sim-paper.toml; do
  if [ ! -e "$prefix/$f" ]; then
    echo "missing after install: $f"
    status=1
  fi
done
# Not `| grep -q`: with pipefail, grep leaving early makes ratemd die of SIGPIPE.
"$prefix/bin/ratemd" --print-keys >"$prefix/keys" && grep -q '^net.listen = ' "$prefix/keys" ||
  { echo "installed ratemd does not run"; status=1; }
[ $status -eq 0 ] && echo "install layout complete"
exit $status
