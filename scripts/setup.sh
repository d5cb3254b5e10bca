#!/usr/bin/env bash
# Installs what hbsph needs on Debian 12 (when missing) and builds it into build/ (or $BUILD_DIR).
# Idempotent: on a ready machine it installs nothing and rebuilds only what changed.
#   HBSPH_WERROR=ON    warnings are errors (CI sets this)
#   HBSPH_SANITIZE=ON  AddressSanitizer + UBSan build (use another BUILD_DIR)
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$here"

packages=(build-essential cmake pkg-config petsc-dev libopenmpi-dev openmpi-bin libhdf5-openmpi-dev
          libmetis-dev libcmocka-dev python3 python3-numpy python3-matplotlib python3-h5py hdf5-tools valgrind)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  sudo_cmd=""
  [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

build_dir=${BUILD_DIR:-build}
werror=${HBSPH_WERROR:-OFF}
[ "${CI:-}" = "true" ] && werror=ON
sanitize=${HBSPH_SANITIZE:-OFF}
build_type=${CMAKE_BUILD_TYPE:-Release}
[ "$sanitize" = "ON" ] && build_type=${CMAKE_BUILD_TYPE:-RelWithDebInfo}

cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE="$build_type" -DHBSPH_WERROR="$werror" -DHBSPH_SANITIZE="$sanitize" >/dev/null
cmake --build "$build_dir" -j "$(nproc)"
echo "setup: built $build_dir/hbsph ($build_type, werror=$werror, sanitize=$sanitize)"
