#!/usr/bin/env bash
# ratem-world's [world] keys: a file and --world.key flags reach the world, a
# bad value names the key (file:line), the short flags win, and without a
# config the output is that of the built-in defaults.
# Usage: world_config_test.sh BUILD_DIR
set -euo pipefail
world=$1/daemons/ratem-world
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

"$world" --seed 1 --duration 60 --csv "$dir/plain" >/dev/null 2>&1
# The defaults written out as a file change nothing.
"$world" --print-keys | sed 's/  #.*//' >"$dir/defaults.toml"
"$world" --seed 1 --duration 60 --config "$dir/defaults.toml" --csv "$dir/defaults" >/dev/null 2>&1
cmp "$dir/plain/samples.csv" "$dir/defaults/samples.csv" || fail "defaults file changed samples"
cmp "$dir/plain/poses.csv" "$dir/defaults/poses.csv" || fail "defaults file changed poses"

# A file: seed and duration reach the world; --seed and --duration win.
printf '[world]\nseed = 1\nduration_s = 60\n' >"$dir/w.toml"
"$world" --config "$dir/w.toml" --csv "$dir/file" >/dev/null 2>&1
cmp "$dir/plain/samples.csv" "$dir/file/samples.csv" || fail "file seed/duration not applied"
printf '[world]\nseed = 5\nduration_s = 10\n' >"$dir/other.toml"
"$world" --config "$dir/other.toml" --seed 1 --duration 60 --csv "$dir/short" >/dev/null 2>&1
cmp "$dir/plain/samples.csv" "$dir/short/samples.csv" || fail "short flags do not win"

# A key flag reaches the world: twice the laser rate, about twice the scans.
"$world" --seed 1 --duration 60 --world.laser_hz=10 --csv "$dir/fast" >/dev/null 2>&1
plain=$(grep -c ',laser,' "$dir/plain/samples.csv")
fast=$(grep -c ',laser,' "$dir/fast/samples.csv")
[ "$fast" -gt $((plain * 3 / 2)) ] || fail "--world.laser_hz=10: $fast laser rows vs $plain"
printf 'world.external = false\n' >"$dir/noext.toml"
"$world" --duration 10 --config "$dir/noext.toml" --csv "$dir/noext" >/dev/null 2>&1
! grep -q ',external,' "$dir/noext/samples.csv" || fail "world.external = false not applied"

# A bad value names the key, with file and line; exit code 2.
printf '[world]\n\nlaser_hz = 0\n' >"$dir/bad.toml"
set +e
"$world" --config "$dir/bad.toml" --csv "$dir/bad" 2>"$dir/err"
code=$?
set -e
[ $code -eq 2 ] || fail "bad file: exit $code"
grep -qF "bad.toml:3: key 'world.laser_hz': must be in (0, 1000] Hz (got 0)" "$dir/err" ||
  fail "bad file: $(cat "$dir/err")"
set +e
"$world" --world.sonar_count=0 --duration 1 2>"$dir/err"
code=$?
"$world" --world.laser_hx=1 --duration 1 2>"$dir/err2"
code2=$?
set -e
[ $code -eq 2 ] || fail "bad flag: exit $code"
grep -qF "command line: key 'world.sonar_count'" "$dir/err" || fail "bad flag: $(cat "$dir/err")"
[ $code2 -eq 2 ] || fail "unknown key: exit $code2"
grep -qF "did you mean 'world.laser_hz'" "$dir/err2" || fail "unknown key: $(cat "$dir/err2")"
"$world" --help | grep -q -- '--world.laser_hz' || fail "--help lists no --world.laser_hz"
echo ok
