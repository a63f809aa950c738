#!/usr/bin/env bash
# The README's key tables are the programs' key listings: every key ratemd
# knows, and ratem-world's [world] and ratem-sim's [scenario] keys, has a row
# with its type and default, and every row names a key a program knows. The
# listings come from the option tables (--print-keys).
# Usage: readme_keys_test.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
readme=$1/README.md
bin=$2/daemons
status=0
declare -A known=()
while IFS= read -r line; do
  key=${line%% = *}
  rest=${line#* = }
  default=${rest%%  # *}
  comment=${rest#*  # }
  type=${comment%%: *}
  known[$key]=1
  row=$(grep -F "| \`$key\` |" "$readme" || true)
  if [ -z "$row" ]; then
    echo "README.md: no row for key $key"
    status=1
    continue
  fi
  # | `key` | type | `default` | meaning |
  shown_type=$(awk -F'|' '{ gsub(/^ *| *$/, "", $3); print $3 }' <<<"$row")
  shown=$(awk -F'|' '{ gsub(/^ *`|` *$/, "", $4); print $4 }' <<<"$row")
  if [ "$shown" != "$default" ]; then
    echo "README.md: key $key shows default $shown, the program has $default"
    status=1
  fi
  if [ "$shown_type" != "$type" ]; then
    echo "README.md: key $key shows type $shown_type, the program has $type"
    status=1
  fi
done < <({
  "$bin/ratemd" --print-keys
  "$bin/ratem-world" --print-keys
  "$bin/ratem-sim" --print-keys | grep '^scenario\.'
} | grep -E '^[a-z_]+\.[a-z0-9_]+ = ')
# Rows of the key tables (| `section.key` | type | `default` | meaning |)
# that no program lists.
while IFS= read -r key; do
  if [ -z "${known[$key]:-}" ]; then
    echo "README.md: row for key $key, which no program knows"
    status=1
  fi
done < <(grep -oE '^\| `[a-z_]+\.[a-z0-9_]+` \| [^|]+ \| `' "$readme" | sed -E 's/^\| `([^`]*)`.*/\1/')
exit $status
