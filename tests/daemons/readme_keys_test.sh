#!/usr/bin/env bash
# The README's key table lists every key ratemd knows, with its default, and
# ratem-world's [world] and ratem-sim's [scenario] keys.
# Usage: readme_keys_test.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
readme=$1/README.md
bin=$2/daemons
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
    echo "README.md: key $key shows default $shown, the program has $default"
    status=1
  fi
done < <({
  "$bin/ratemd" --print-keys
  "$bin/ratem-world" --print-keys
  "$bin/ratem-sim" --print-keys | grep '^scenario\.'
} | grep -E '^[a-z_]+\.[a-z0-9_]+ = ')
exit $status
