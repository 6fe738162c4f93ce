#!/usr/bin/env bash
# Runs stimshell's default study end to end on a fresh Debian machine with a Rust toolchain:
# installs the Debian packages the build needs when they are missing, builds in release mode,
# runs studies/plate_natural_curvature.json into out/plate_natural_curvature/, and draws its
# bifurcation diagrams and eigenvalue traces into out/plate_natural_curvature/plots/.
set -euo pipefail
cd "$(dirname "$0")/.."

bash scripts/install-deps.sh

study="${1:-studies/plate_natural_curvature.json}"
name="$(basename "$study" .json)"
cargo build --release --locked 2>/dev/null || cargo build --release
./target/release/stimshell check "$study"
./target/release/stimshell run "$study" --out "out/$name"
./target/release/stimshell plot "out/$name"
./target/release/stimshell plot "out/$name" --kind eigenvalues
echo "results: out/$name/result.json (all steps also in out/$name/steps.jsonl), figures in out/$name/plots/"
