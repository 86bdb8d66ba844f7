#!/usr/bin/env bash
# The test suite: installs what is missing, then runs every test on the default Vulkan device
# (lavapipe in CI) with validation and synchronization validation on. Uses cargo-nextest (one
# process per test) when installed, else `cargo test`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
[ -x "$HOME/.cargo/bin/cargo" ] && export PATH="$HOME/.cargo/bin:$PATH"
cargo test --locked --workspace --doc
if cargo nextest --version >/dev/null 2>&1; then
  cargo nextest run --locked --workspace --no-fail-fast "$@"
else
  cargo test --locked --workspace --no-fail-fast "$@"
fi
