/* Domain decomposition over a background grid of cells no narrower than the interaction reach
   (kernel support + Verlet skin), migration of particles to the owners of their cells, and the halo:
   ghost copies of every particle within reach of a rank boundary or a periodic boundary, refreshed from
   their owners through one PetscSF (roots: owned particles, leaves: ghost slots). On one rank the SF
   only copies locally (periodic images), so no MPI traffic happens.

   The cell map is distributed (src/cellmap.c): no rank holds data of the global number of cells or
   ranks. A rank holds
     - its own cells (sorted ids, their particle counts and their order along the curve),
     - the ring: the cells next to its own that other ranks own, with their owners (the halo's and the
       migration's destinations; a particle moves less than a cell between rebuilds),
     - a block of the directory: the owner of every cell whose position along the curve falls in this
       rank's home block (curve positions [dir_start, dir_start + ndir)), asked by a sparse query for any
       cell outside its own and ring cells (restart, large moves, repartition).
   The curve orders the cells: Morton (Z-order) for -partition sfc and graph, the slab axis slowest for
   -partition slab. Home blocks and the curve partitions are contiguous along it, so a curve partition is
   an exclusive prefix sum of particle counts over the ranks (O(1) data per rank). */
#pragma once
#include <petscsf.h>
#include <petscvec.h>
#include <hbsph/particles.h>

typedef enum { HBSPH_PARTITION_SFC, HBSPH_PARTITION_SLAB, HBSPH_PARTITION_GRAPH, HBSPH_PARTITION_METIS } HbsphPartitionType;
extern const char *const HbsphPartitionTypes[];

/* A rank that holds ghosts of a cell's particles, and the periodic image: the ghost sits at x - wrap len. */
typedef struct {
  PetscMPIInt rank;
  PetscInt    wrap[HBSPH_MAX_DIM];
} HbsphGhostTarget;

typedef struct {
  MPI_Comm    comm;
  PetscMPIInt rank, size;
  PetscInt    dim;
  PetscReal   lo[HBSPH_MAX_DIM], hi[HBSPH_MAX_DIM], len[HBSPH_MAX_DIM];
  PetscBool   periodic[HBSPH_MAX_DIM];
  PetscReal   reach; /* kernel support + skin: the minimum cell width */
  PetscInt    ncell[HBSPH_MAX_DIM], ncells;
  PetscReal   cell[HBSPH_MAX_DIM];

  /* the curve, fixed when the map is first set up (HbsphCellMapSetHome or HbsphCellMapSetFromOwnerVec) */
  PetscBool curve_slab;                 /* the slab axis slowest (-partition slab), else Morton */
  PetscInt  levels;                     /* Morton tree depth: 2^levels >= every ncell[k] */
  PetscInt  slab_order[HBSPH_MAX_DIM];  /* slab curve: axes from slowest to fastest */

  /* the distributed cell map (src/cellmap.c) */
  PetscInt          nown, *own;    /* cells owned here, sorted by id */
  PetscInt         *own_curve;     /* own_curve[k]: position of own[k] along the curve among the own cells */
  PetscInt         *own_count;     /* owned particles per own cell at the last rebuild */
  PetscInt          nring, *ring;  /* cells next to the own ones owned elsewhere, sorted by id */
  PetscMPIInt      *ring_owner;
  PetscInt         *tgt_off;       /* nown + 1: per own cell, its ghost targets tgt[tgt_off[k] .. tgt_off[k+1]) */
  HbsphGhostTarget *tgt;
  PetscInt          nnbr;          /* neighbour ranks: the owners of the ring cells */
  PetscInt          dir_start, ndir; /* home block of the directory, by curve position */
  PetscInt         *dir_cell;      /* ndir: the cells of the home block, in curve order */
  PetscMPIInt      *dir_owner;     /* ndir: their owners */

  HbsphPartitionType ptype;
  PetscReal          imbalance_tol; /* repartition when max/mean owned count exceeds this */
  PetscBool          partitioned;
  PetscInt           n_partitions, n_rebuilds;
  PetscReal          last_imbalance, partition_imbalance; /* now, and just after the last partition */
  PetscInt64         n_queries;     /* directory look-ups of cells outside own + ring (migration), for the tests and benchmarks */

  PetscSF      halo;
  MPI_Datatype unit[16]; /* contiguous units of 1..15 reals, created on first use */
  PetscInt     n_halo_remote; /* ghosts whose owner is another rank */
  PetscInt     n_halo_ranks;  /* ranks this rank receives ghosts from */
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
/* Bytes of the cell map on this rank (own cells, ring, ghost targets, directory block). */
PetscErrorCode HbsphDomainMapBytes(const HbsphDomain *D, PetscInt64 *bytes);

/* The distributed cell map (src/cellmap.c). */
PetscErrorCode HbsphCellMapCreate(HbsphDomain *D);
PetscErrorCode HbsphCellMapDestroy(HbsphDomain *D);
PetscInt       HbsphCellCurveIndex(const HbsphDomain *D, PetscInt c); /* position along the curve, in [0, ncells) */
PetscMPIInt    HbsphCellHome(const HbsphDomain *D, PetscInt c);       /* the rank holding c's directory entry */
PetscInt       HbsphCellOwnIndex(const HbsphDomain *D, PetscInt c);   /* index in D->own, or -1 */
/* The owner of cell c if this rank knows it (own or ring cell), else -1. */
PetscMPIInt    HbsphCellKnownOwner(const HbsphDomain *D, PetscInt c);
/* The cells next to c (3^dim - 1 offsets, periodic wrap), with the image shift of each: returns the count. */
PetscInt       HbsphCellNeighbours(const HbsphDomain *D, PetscInt c, PetscInt nb[], PetscInt wrap[][HBSPH_MAX_DIM]);
/* Owners of n cells (any cells): known ones locally, the others from their homes (collective). */
PetscErrorCode HbsphCellMapLookup(HbsphDomain *D, PetscInt n, const PetscInt cells[], PetscMPIInt owner[]);
/* Every rank owns its home block (the map before the first partition). */
PetscErrorCode HbsphCellMapSetHome(HbsphDomain *D);
/* New owners of this rank's own cells (newowner[k] for own[k]): the directory is updated and the own
   cells, ring and ghost targets are rebuilt (collective). */
PetscErrorCode HbsphCellMapSetOwners(HbsphDomain *D, const PetscMPIInt newowner[]);
/* The map as a Vec of owners in cell-id order (block rows by id: rank r holds ids [r N/P, (r+1) N/P)), for
   the checkpoint's /owner; and the map set from such a Vec. */
PetscErrorCode HbsphCellMapGetOwnerVec(HbsphDomain *D, Vec *owner);
PetscErrorCode HbsphCellMapSetFromOwnerVec(HbsphDomain *D, Vec owner);
PetscInt       HbsphCellIdBlockStart(const HbsphDomain *D, PetscMPIInt r);

/* Halo refresh of a field of `bs` reals per particle; positions add the periodic shift. */
PetscErrorCode HbsphHaloUpdate(HbsphDomain *D, HbsphParticles *P, PetscReal *field, PetscInt bs);
PetscErrorCode HbsphHaloUpdateBegin(HbsphDomain *D, HbsphParticles *P, PetscReal *field, PetscInt bs);
PetscErrorCode HbsphHaloUpdateEnd(HbsphDomain *D, HbsphParticles *P, PetscReal *field, PetscInt bs);
PetscErrorCode HbsphHaloUpdatePositions(HbsphDomain *D, HbsphParticles *P);
PetscErrorCode HbsphHaloUpdateInt(HbsphDomain *D, HbsphParticles *P, PetscInt *field);

/* Group n items by destination rank (no arrays of the communicator's size). Free with
   PetscFree3(toranks, tocounts, order). */
PetscErrorCode HbsphExchangePlan(PetscInt n, const PetscMPIInt dest[], PetscMPIInt self, PetscInt *nto, PetscMPIInt **toranks, PetscInt **tocounts, PetscInt **order);
/* Sparse exchange of fixed-size real records: tocounts[r] records go to toranks[r] (no self). */
PetscErrorCode HbsphExchangeRecords(MPI_Comm comm, PetscInt rec, PetscInt nto, const PetscMPIInt toranks[], const PetscInt tocounts[], const PetscReal *sendbuf, PetscInt *nrecv, PetscReal **recvbuf, PetscMPIInt **recvrank);
/* Record i (of rec reals) to dest[i]; records to self are not sent. */
PetscErrorCode HbsphExchangeSend(MPI_Comm comm, PetscMPIInt self, PetscInt n, const PetscMPIInt dest[], PetscInt rec, const PetscReal *records, PetscInt *nrecv, PetscReal **recvbuf, PetscMPIInt **recvrank);
