#!/usr/bin/env bash
# build_example.sh BUILD_DIR EXAMPLE_DIR SCRATCH: install, configure the example against the
# installed package, build and run it.
set -euo pipefail
build=$1; example=$2; scratch=$3
rm -rf "$scratch"
cmake --install "$build" --prefix "$scratch/prefix" > /dev/null
cmake -S "$example" -B "$scratch/build" -DCMAKE_PREFIX_PATH="$scratch/prefix" -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build "$scratch/build" > /dev/null
"$scratch/build/drop_on_plate"
