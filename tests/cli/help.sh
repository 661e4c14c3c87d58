#!/usr/bin/env bash
# help.sh DEMCAL CLI_SOURCE_DIR: every command of `demcal --help` answers `demcal NAME --help`
# with exit status 0, its usage and its documentation page, and each command source's options
# are named in the usage of a command that source serves (an option added to a command but not
# to its usage fails). Sources: cmd_NAME*.cpp per command, cmd_campaign_run.cpp for campaigns,
# cmd_import.cpp for import and export, cmd_synth.cpp for synth and effects, execution.cpp
# (--jobs, --executor) for the commands that run simulations.
set -euo pipefail
demcal=$1
src=$2
commands=$("$demcal" --help | awk '/^commands:/ { on = 1; next } on && /^  [a-z]/ { print $1 }')
[ -n "$commands" ] || { echo "no commands in demcal --help"; exit 1; }
declare -A usage
for c in $commands; do
  out=$("$demcal" "$c" --help) || { echo "demcal $c --help: exit status $?"; exit 1; }
  grep -q "^usage:" <<<"$out" || { echo "demcal $c --help: no usage"; echo "$out"; exit 1; }
  grep -q "^demcal $c" <<<"$out" || { echo "demcal $c --help: no synopsis of $c"; exit 1; }
  grep -q "docs/[a-z0-9_]*\.md" <<<"$out" || { echo "demcal $c --help: no docs page"; exit 1; }
  usage[$c]=$out
done
# The commands a source file serves (only those this build has: others are left out of --help).
served_by() {
  local f=$1 c out=""
  for c in $commands; do
    case "$f" in
      cmd_"$c".cpp | cmd_"$c"_*.cpp) out+=" $c" ;;
      cmd_campaign_run.cpp) [ "$c" = campaigns ] && out+=" $c" ;;
      cmd_import.cpp) [ "$c" = export ] && out+=" $c" ;;
      cmd_synth.cpp) [ "$c" = effects ] && out+=" $c" ;;
      execution.cpp) case "$c" in calibrate | campaigns | compare | diagnose | synth) out+=" $c" ;; esac ;;
    esac
  done
  echo "$out"
}
missing=0
checked=0
for path in "$src"/*.cpp; do
  f=$(basename "$path")
  cmds=$(served_by "$f")
  [ -n "$cmds" ] || continue
  text=""
  for c in $cmds; do text+="${usage[$c]}"$'\n'; done
  for opt in $(grep -o '"--[a-z0-9-]*"' "$path" | tr -d '"' | sort -u); do
    case "$opt" in --help | --version) continue ;; esac
    checked=$((checked + 1))
    if ! grep -qE -- "$opt([^a-z0-9-]|\$)" <<<"$text"; then
      echo "the option $opt is read by $f but the usage of$cmds does not name it"
      missing=1
    fi
  done
done
[ "$missing" -eq 0 ] || exit 1
echo "ok: $(wc -w <<<"$commands") commands, $checked options each in its command's usage"
