/* Domain decomposition over a background grid of cells no narrower than the interaction reach
   (kernel support + Verlet skin), migration of particles to the owners of their cells, and the halo:
   ghost copies of every particle within reach of a rank boundary or a periodic boundary, refreshed from
   their owners through one PetscSF (roots: owned particles, leaves: ghost slots). On one rank the SF
   only copies locally (periodic images), so no MPI traffic happens. */
#pragma once
#include <petscsf.h>
#include <hbsph/particles.h>

typedef enum { HBSPH_PARTITION_SLAB, HBSPH_PARTITION_METIS } HbsphPartitionType;
extern const char *const HbsphPartitionTypes[];

typedef struct {
  MPI_Comm    comm;
  PetscMPIInt rank, size;
  PetscInt    dim;
  PetscReal   lo[HBSPH_MAX_DIM], hi[HBSPH_MAX_DIM], len[HBSPH_MAX_DIM];
  PetscBool   periodic[HBSPH_MAX_DIM];
  PetscReal   reach; /* kernel support + skin: the minimum cell width */
  PetscInt    ncell[HBSPH_MAX_DIM], ncells;
  PetscReal   cell[HBSPH_MAX_DIM];
  PetscMPIInt *owner; /* cell -> rank, the same on every rank */

  HbsphPartitionType ptype;
  PetscReal          imbalance_tol; /* repartition when max/mean owned count exceeds this */
  PetscBool          partitioned;
  PetscInt           n_partitions, n_rebuilds;
  PetscReal          last_imbalance, partition_imbalance; /* now, and just after the last partition */

  PetscSF      halo;
  MPI_Datatype unit[16]; /* contiguous units of 1..15 reals, created on first use */
  PetscInt     n_halo_remote; /* ghosts whose owner is another rank */
} HbsphDomain;

PetscErrorCode HbsphDomainCreate(MPI_Comm comm, PetscInt dim, const PetscReal lo[], const PetscReal hi[], const PetscBool periodic[], PetscReal reach, HbsphDomain **D);
PetscErrorCode HbsphDomainSetFromOptions(HbsphDomain *D);
PetscErrorCode HbsphDomainDestroy(HbsphDomain **D);
PetscErrorCode HbsphDomainView(HbsphDomain *D, HbsphParticles *P, PetscViewer viewer);

PetscInt       HbsphDomainCellOf(const HbsphDomain *D, const PetscReal *x);
PetscErrorCode HbsphDomainPartition(HbsphDomain *D, HbsphParticles *P);
PetscErrorCode HbsphDomainImbalance(HbsphDomain *D, HbsphParticles *P, PetscReal *imbalance);
PetscErrorCode HbsphDomainMigrate(HbsphDomain *D, HbsphParticles *P);
PetscErrorCode HbsphDomainBuildHalo(HbsphDomain *D, HbsphParticles *P);
PetscErrorCode HbsphDomainRebuild(HbsphDomain *D, HbsphParticles *P);

/* Halo refresh of a field of `bs` reals per particle; positions add the periodic shift. */
PetscErrorCode HbsphHaloUpdate(HbsphDomain *D, HbsphParticles *P, PetscReal *field, PetscInt bs);
PetscErrorCode HbsphHaloUpdateBegin(HbsphDomain *D, HbsphParticles *P, PetscReal *field, PetscInt bs);
PetscErrorCode HbsphHaloUpdateEnd(HbsphDomain *D, HbsphParticles *P, PetscReal *field, PetscInt bs);
PetscErrorCode HbsphHaloUpdatePositions(HbsphDomain *D, HbsphParticles *P);
PetscErrorCode HbsphHaloUpdateInt(HbsphDomain *D, HbsphParticles *P, PetscInt *field);

/* From per-rank record counts (count[size]), the destination list of a sparse exchange and the start of
   each destination's group in the send buffer (offset[size + 1]). Free with PetscFree2(toranks, tocounts). */
PetscErrorCode HbsphExchangePlan(PetscMPIInt size, const PetscInt count[], PetscInt offset[], PetscInt *nto, PetscMPIInt **toranks, PetscInt **tocounts);
/* Sparse exchange of fixed-size real records: groups[r] records go to toranks[r] (no self). */
PetscErrorCode HbsphExchangeRecords(MPI_Comm comm, PetscInt rec, PetscInt nto, const PetscMPIInt toranks[], const PetscInt tocounts[], const PetscReal *sendbuf, PetscInt *nrecv, PetscReal **recvbuf, PetscMPIInt **recvrank);
