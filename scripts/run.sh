#!/usr/bin/env bash
# Sets up (scripts/setup.sh) and runs the default job: the Herschel-Bulkley Poiseuille benchmark on 2
# ranks. Extra arguments go to hbsph, e.g. `bash scripts/run.sh -ny 41 -output_dir out/ny41`.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$here"
bash scripts/setup.sh
source scripts/mpi_env.sh
ranks=${HBSPH_RANKS:-2}
out="out/poiseuille-$(date +%Y%m%d-%H%M%S)"
echo "run.sh: results go to $out"
exec mpiexec $HBSPH_MPIEXEC_FLAGS -n "$ranks" build/hbsph -options_file inputs/poiseuille.opts -output_dir "$out" "$@"
