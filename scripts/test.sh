#!/usr/bin/env bash
# The whole test suite (the README's second command, and what .ci/run runs):
# formatting, lints with warnings as errors, the shared contracts built
# without the GPU feature (as the trainer uses them), then every test.
set -euo pipefail
cd "$(dirname "$0")/.."
step() { echo "test.sh: $*" >&2; }

step "cargo fmt --check"
cargo fmt --all --check
step "cargo clippy (workspace, all targets, -D warnings)"
cargo clippy --workspace --all-targets --quiet -- -D warnings
step "cargo clippy (sarnet-renderer without the gpu feature)"
cargo clippy -p sarnet-renderer --no-default-features --lib --quiet -- -D warnings
step "cargo test --workspace"
cargo test --workspace "$@"
