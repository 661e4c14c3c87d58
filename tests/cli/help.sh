#!/usr/bin/env bash
# help.sh DEMCAL CLI_SOURCE_DIR: every command of `demcal --help` answers `demcal NAME --help`
# with exit status 0, its usage and its documentation page, and the usages together name every
# option the command sources read (an option added to a command but not to its usage fails).
set -euo pipefail
demcal=$1
src=$2
commands=$("$demcal" --help | awk '/^commands:/ { on = 1; next } on && /^  [a-z]/ { print $1 }')
[ -n "$commands" ] || { echo "no commands in demcal --help"; exit 1; }
all=""
for c in $commands; do
  out=$("$demcal" "$c" --help) || { echo "demcal $c --help: exit status $?"; exit 1; }
  grep -q "^usage:" <<<"$out" || { echo "demcal $c --help: no usage"; echo "$out"; exit 1; }
  grep -q "^demcal $c" <<<"$out" || { echo "demcal $c --help: no synopsis of $c"; exit 1; }
  grep -q "docs/[a-z0-9_]*\.md" <<<"$out" || { echo "demcal $c --help: no docs page"; exit 1; }
  all+="$out"$'\n'
done
missing=0
for opt in $(grep -ho '"--[a-z0-9-]*"' "$src"/*.cpp | tr -d '"' | sort -u); do
  case "$opt" in --help | --version) continue ;; esac
  if ! grep -q -- "$opt\b" <<<"$all"; then
    echo "the option $opt is read by $(grep -l -- "\"$opt\"" "$src"/*.cpp | tr '\n' ' ')but no usage names it"
    missing=1
  fi
done
[ "$missing" -eq 0 ] || exit 1
echo "ok: $(wc -w <<<"$commands") commands, every option in a usage"
