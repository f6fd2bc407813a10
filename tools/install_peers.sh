#!/usr/bin/env bash
# Installs the peer code the benchmarks compare against: Debian's LAMMPS (binary `lmp`, with
# the GRANULAR package) and OpenMPI's mpirun for the 2-rank runs. Idempotent. Only needed for
# bench/compare_lammps.py; the build and the tests do not use it.
set -euo pipefail
packages=(lammps openmpi-bin)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "install_peers: installing ${missing[*]}"
  sudo_cmd=""; [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo_cmd apt-get update -qq
  $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
command -v lmp >/dev/null && command -v mpirun >/dev/null
echo "install_peers: $(command -v lmp), $(command -v mpirun)"
