#!/usr/bin/env bash
# The test suite: installs what is missing, checks formatting and lints, then runs every test on
# the default Vulkan device (lavapipe in CI) with validation and synchronization validation on.
# Uses cargo-nextest (one process per test) when installed, else `cargo test`. Every temporary
# file a test makes goes under one folder that is removed when the run ends, pass or fail.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
[ -x "$HOME/.cargo/bin/cargo" ] && export PATH="$HOME/.cargo/bin:$PATH"
test_tmp="$(mktemp -d "${TMPDIR:-/tmp}/shadel-test.XXXXXX")"
trap 'rm -rf "$test_tmp"' EXIT
export TMPDIR="$test_tmp"
cargo fmt --all --check
cargo clippy --locked --workspace --all-targets -- -D warnings
cargo test --locked --workspace --doc
if cargo nextest --version >/dev/null 2>&1; then
  cargo nextest run --locked --workspace --no-fail-fast "$@"
else
  cargo test --locked --workspace --no-fail-fast "$@"
fi
