/* The particle store: owned particles first (fluid, then wall), halo ghosts after them.
     [0, n_fluid)            owned fluid particles (the unknowns of the viscous solve)
     [n_fluid, n_owned)      owned wall particles
     [n_owned, n_owned + n_ghost)  ghost copies of other ranks' particles and periodic images
   Fields are structure-of-arrays; "migrating" fields travel with a particle to its new owner, the others
   are scratch recomputed every step. */
#pragma once
#include <petscsys.h>
#include <hbsph/kernel.h>

/* Wall particles stand for no-slip walls (the viscous term and the shear rate see their velocity, at rest,
   moving, or extrapolated by -wall_velocity) or free-slip walls (HBSPH_KIND_SLIP_WALL: they show a fluid
   particle its own tangential velocity and their own normal one, HbsphSlipWallDifference: no tangential
   stress, the normal motion resisted as at a no-slip wall); pressure, continuity and shifting treat both
   alike. */
typedef enum { HBSPH_KIND_FLUID = 0, HBSPH_KIND_WALL = 1, HBSPH_KIND_SLIP_WALL = 2 } HbsphKind;

/* Optional groups of scratch fields, allocated only for runs that use them (HbsphParticlesEnableFields):
   the others stay NULL and cost no memory. */
typedef enum {
  HBSPH_FIELDS_OPERATORS    = 1, /* G ... s1: any operator option other than the paper's (operators.h) */
  HBSPH_FIELDS_FREE_SURFACE = 2  /* fs, fsn, lambda: scenes with a free surface */
} HbsphFieldGroup;

typedef struct {
  PetscInt dim;
  PetscInt n_owned, n_fluid, n_ghost, capacity;
  PetscInt fields; /* the optional groups allocated (HbsphFieldGroup bits) */

  /* migrating */
  PetscReal *x;    /* position, dim */
  PetscReal *u;    /* velocity, dim */
  PetscReal *rho;  /* density */
  PetscReal *mass; /* mass */
  PetscReal *gid;  /* global identity (exact in a double up to 2^53) */
  PetscReal *kind; /* HbsphKind */
  PetscReal *du;   /* velocity change over the last step, dim (the predictor of the implicit solve) */
  /* scratch */
  PetscReal *p;       /* pressure */
  PetscReal *gd;      /* shear rate */
  PetscReal *mu;      /* effective viscosity */
  PetscReal *drho;    /* D rho / Dt */
  PetscReal *acc;     /* acceleration of the explicit step (pressure + body), dim */
  PetscReal *gradrho; /* renormalised density gradient, dim */
  PetscReal *uold;    /* velocity at the start of the step, dim */
  PetscReal *xref;    /* position at the last neighbour-list build, dim */
  PetscReal *shift;   /* ghosts: periodic shift added to the owner's position, dim */
  PetscReal *av;      /* viscous acceleration, dim */
  PetscReal *vol;     /* m / rho, read by the pair loops: set by HbsphParticlesComputeVolumes whenever rho changes */
  PetscReal *prho2;   /* p / rho^2, read by the pressure term: likewise, whenever p changes */
  PetscReal *wdist;   /* walls: distance to the wall surface (-wall_velocity morris) */
  PetscReal *wnormal; /* walls: unit normal of the wall surface, from the fluid into the wall, dim */
  PetscReal *woffset; /* walls: offset c of the surface's tangent plane {y : wnormal . y = c} */
  PetscReal *dr;      /* particle shifting displacement of this step, dim */
  PetscReal *G;       /* velocity gradient d u_a / d x_b, dim*dim (owned fluid; ghosts too with -shear_rate pair) */
  PetscReal *R;       /* gradient matrix, G = S R (operators.h), dim*dim, owned fluid */
  PetscReal *Gs;      /* the shear rate's gradient 2 G - <G> of -shear_gradient deconvolved, dim*dim */
  PetscReal *mls;     /* its interpolation: b_i (dim) and 1/s_i, HBSPH_MAX_DIM + 1 */
  PetscReal *nlap;    /* second moment n_i of -visc_operator normalised (owned fluid and ghosts) */
  PetscReal *acons;   /* A_i of -visc_operator consistent, HBSPH_SYM_MAX */
  PetscReal *s1;      /* sum_j K_ij (A_i : e e) r_ji of -visc_operator consistent, dim */
  PetscReal *fs;      /* free surface (scenes with one): class HBSPH_FS_INTERIOR, _VICINITY, _SURFACE (free_surface.h) */
  PetscReal *fsn;     /* free surface: outward unit normal, dim (0 where undefined) */
  PetscReal *lambda;  /* free surface: smallest eigenvalue of the renormalisation matrix (all neighbours) */
  PetscInt  *row;     /* fluid particles: global row of the viscous unknown (ghosts: the owner's row) */
} HbsphParticles;

#define HBSPH_PARTICLE_MIGRATING_FIELDS 7
#define HBSPH_PARTICLE_MAX_RECORD (3 * HBSPH_MAX_DIM + 4)

PetscErrorCode HbsphParticlesCreate(PetscInt dim, HbsphParticles **P);
PetscErrorCode HbsphParticlesDestroy(HbsphParticles **P);
void           HbsphParticlesComputeVolumes(HbsphParticles *P, PetscBool pressure);
PetscErrorCode HbsphParticlesReserve(HbsphParticles *P, PetscInt capacity);
PetscErrorCode HbsphParticlesEnableFields(HbsphParticles *P, PetscInt groups);
PetscErrorCode HbsphParticlesRecordSize(const HbsphParticles *P, PetscInt *record);
PetscErrorCode HbsphParticlesPack(const HbsphParticles *P, PetscInt i, PetscReal *record);
PetscErrorCode HbsphParticlesUnpack(HbsphParticles *P, PetscInt i, const PetscReal *record);
PetscErrorCode HbsphParticlesAppend(HbsphParticles *P, const PetscReal *x, const PetscReal *u, PetscReal rho, PetscReal mass, PetscInt64 gid, HbsphKind kind);
PetscErrorCode HbsphParticlesCountFluid(HbsphParticles *P);
PetscErrorCode HbsphParticlesGlobalCounts(const HbsphParticles *P, MPI_Comm comm, PetscInt64 *n_fluid, PetscInt64 *n_total);

/* The velocity difference a free-slip wall particle (normal n of its wall surface, velocity U) shows a
   fluid particle of velocity u_i: du = -(n . (u_i - U)) n, the normal part of the no-slip wall's
   difference at rest, and no tangential part (a ghost with u_i's tangential velocity). */
static inline void HbsphSlipWallDifference(PetscInt d, const PetscReal *n, const PetscReal *ui, const PetscReal *U, PetscReal *du)
{
  PetscReal s = 0.0;
  for (PetscInt a = 0; a < d; a++) s += n[a] * (ui[a] - U[a]);
  for (PetscInt a = 0; a < d; a++) du[a] = -s * n[a];
}

static inline PetscBool HbsphIsSlipWall(const HbsphParticles *P, PetscInt i)
{
  return P->kind[i] == (PetscReal)HBSPH_KIND_SLIP_WALL ? PETSC_TRUE : PETSC_FALSE;
}

static inline PetscBool HbsphIsFluid(const HbsphParticles *P, PetscInt i)
{
  return P->kind[i] == (PetscReal)HBSPH_KIND_FLUID ? PETSC_TRUE : PETSC_FALSE;
}
