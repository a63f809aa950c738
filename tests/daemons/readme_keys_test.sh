#!/usr/bin/env bash
# The README's key table lists every key ratemd knows, with its default.
# Usage: readme_keys_test.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
readme=$1/README.md
ratemd=$2/daemons/ratemd
status=0
while IFS= read -r line; do
  key=${line%% = *}
  rest=${line#* = }
  default=${rest%%  # *}
  row=$(grep -F "| \`$key\` |" "$readme" || true)
  if [ -z "$row" ]; then
    echo "README.md: no row for key $key"
    status=1
    continue
  fi
  # | `key` | type | `default` | meaning |
  shown=$(awk -F'|' '{ gsub(/^ *`|` *$/, "", $4); print $4 }' <<<"$row")
  if [ "$shown" != "$default" ]; then
    echo "README.md: key $key shows default $shown, ratemd has $default"
    status=1
  fi
done < <("$ratemd" --print-keys | grep -E '^[a-z_]+\.[a-z0-9_]+ = ')
exit $status
