#!/usr/bin/env bash
# GPU checks of the trainer, for a machine with a GPU (they are not part of the CPU-only CI):
#   1. the same weights give the same outputs on cpu, wgpu and cuda within 1e-4
#      (trainer/tests/model_backends.rs),
#   2. data-parallel gradients over two wgpu devices match one device's
#      (trainer/tests/model_data_parallel.rs),
#   3. training samples/s and inference ms of each GPU backend, against PyTorch CUDA
#      where the venv of scripts/bench_torch_reference.py exists.
# Usage: scripts/gpu_checks.sh [FEATURES]   (default "wgpu,cuda"; "wgpu" where CUDA is absent)
# The cuda feature's build downloads an LLVM bundle (tracel-llvm-bundler, into
# ~/.local/share/tracel/): on a machine without internet access copy that folder over first.
# Writes one JSON line per benchmark to stdout; build and test logs go to stderr.
set -euo pipefail
cd "$(dirname "$0")/.."
features=${1:-wgpu,cuda}
cargo test -p sarnet-trainer --release --features "$features" \
    --test model_backends --test model_data_parallel -- --nocapture >&2
cargo build --release --features "$features" >&2
torch_python=${SARNET_TORCH_PYTHON:-$HOME/.cache/sarnet-torch-venv/bin/python}
for backend in ${features//,/ }; do
    args=(bench train --backend "$backend" --steps 10 --infer-runs 50)
    if [[ $backend == cuda && -x $torch_python ]]; then
        args+=(--vs-torch --torch-python "$torch_python")
    fi
    ./target/release/sarnet "${args[@]}" | tr -d '\n '
    echo
done
