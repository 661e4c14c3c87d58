#!/usr/bin/env bash
# expect.sh EXIT_STATUS PATTERN CMD...: runs CMD, requires its exit status and that PATTERN
# (an extended regex) appears in its stdout+stderr.
set -u
want=$1; pattern=$2; shift 2
out=$("$@" 2>&1); got=$?
if [ "$got" != "$want" ]; then
  echo "expected exit status $want, got $got from: $*"; echo "$out"; exit 1
fi
if ! grep -Eq -- "$pattern" <<<"$out"; then
  echo "output of $* does not match /$pattern/:"; echo "$out"; exit 1
fi
echo "ok: exit $got, matched /$pattern/"
