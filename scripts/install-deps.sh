#!/usr/bin/env bash
# Installs the Debian packages stimshell needs when they are missing: a C toolchain for linking
# and ARPACK (libarpack2-dev, with BLAS/LAPACK and gfortran's runtime) for the eigenvalues.
set -euo pipefail
packages=(gcc libc6-dev libarpack2-dev)
missing=()
for p in "${packages[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing missing Debian packages: ${missing[*]}"
  sudo_cmd=""; [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  $sudo_cmd apt-get install -y --no-install-recommends "${missing[@]}"
fi
