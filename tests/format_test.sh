#!/usr/bin/env bash
# Every C++ source of the repository is formatted by the repo's .clang-format.
# Usage: format_test.sh SOURCE_DIR
set -euo pipefail
cd "$1"
command -v clang-format >/dev/null || { echo "SKIP: clang-format not installed"; exit 77; }
bad=0
while IFS= read -r f; do
  if ! clang-format --dry-run -Werror "$f" >/dev/null 2>&1; then
    echo "not clang-formatted: $f"
    bad=1
  fi
done < <(git ls-files '*.cc' '*.h' 2>/dev/null || find libratem daemons tests bench -name '*.cc' -o -name '*.h')
[ $bad -eq 0 ] && echo "all sources formatted"
exit $bad
