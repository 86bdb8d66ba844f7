#!/usr/bin/env bash
# The main job: installs what is missing, then renders the default scene (the Cornell box) with
# os-htex (virtualized object-space shading with ReSTIR GI, the scene's 2 bounces) into out/cornell/. Extra arguments
# go to `shadel render` (e.g. --size 512x512 --frames 64).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
[ -x "$HOME/.cargo/bin/cargo" ] && export PATH="$HOME/.cargo/bin:$PATH"
cargo run --release --locked -q -p shadel-tools --bin shadel -- \
  render scenes/cornell.toml --method os-htex --frames 16 --size 256x256 --out out/cornell "$@"
