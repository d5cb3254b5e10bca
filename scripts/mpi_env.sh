# Sourced by the scripts: lets Open MPI run as root (CI does) and on more ranks than cores.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_rmaps_base_oversubscribe=1
# No InfiniBand/UCX on these machines: keep Open MPI quiet and on shared memory + TCP loopback.
export OMPI_MCA_btl=self,vader,tcp OMPI_MCA_pml=ob1 OMPI_MCA_btl_vader_single_copy_mechanism=none
# mpiexec prints a banner whenever a rank exits non-zero; hbsph's refusals are one line of their own
export OMPI_MCA_orte_execute_quiet=1
HBSPH_MPIEXEC_FLAGS="--allow-run-as-root --oversubscribe"
