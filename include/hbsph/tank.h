/* Tanks and fluid blocks, shared by the scenes with a free surface that stand on a floor (tank, dambreak,
   slump); src/tank_geometry.c.

   A tank: a floor y = 0 under lo[k] <= x_k <= hi[k] (k = 0, and 2 in 3D), side walls on the faces
   x_k = lo[k] and x_k = hi[k] from the floor up to y = wall_top, open at the top; -wall_layers rows of wall
   particles behind every wall surface (the corner blocks included). A fluid block inside it: a box
   (blo..bhi; a rectangle in 2D) or, in 3D, an upright cylinder of radius `radius` about the axis through
   (centre[0], ., centre[2]) from y = blo[1] to y = bhi[1]. Particles sit on the lattice of spacing dx with
   the floor and the tank's ends half a spacing from the nearest rows ((i + 1/2) dx from lo[k], y = (j + 1/2)
   dx), the fluid on the lattice points inside the block, at rest, with the hydrostatic density of its depth
   below the block's top (free_surface.h) and mass rho dx^d. Releasing the block at t = 0 is the gate or
   mould removed. */
#pragma once
#include <hbsph/hbsph.h>

typedef enum { HBSPH_BLOCK_BOX, HBSPH_BLOCK_CYLINDER } HbsphBlockShape;

typedef struct {
  PetscInt        dim, layers;
  PetscReal       dx;
  PetscReal       lo[HBSPH_MAX_DIM], hi[HBSPH_MAX_DIM]; /* the tank's inside along x (and z); index 1 unused */
  PetscReal       wall_top;                             /* height of the side walls above the floor */
  HbsphBlockShape shape;
  PetscReal       blo[HBSPH_MAX_DIM], bhi[HBSPH_MAX_DIM]; /* the block's box (the cylinder's height in index 1) */
  PetscReal       centre[HBSPH_MAX_DIM], radius;          /* the cylinder */
  PetscBool       slip;                                   /* the walls free slip (HBSPH_KIND_SLIP_WALL), else no slip */
} HbsphTank;

/* This rank's share of the tank's wall particles and the block's fluid particles. */
PetscErrorCode HbsphTankCreateParticles(HbsphSim sim, const HbsphTank *t);
/* The number of particles HbsphTankCreateParticles makes over all ranks: the wall lattice points exactly,
   the block's fluid from its volume (to the lattice's rounding at the block's surface). */
PetscReal HbsphTankParticleEstimate(const HbsphTank *t);
/* The signed distance of x from the tank's inner surface (floor and side walls), positive in the walls, and
   the unit normal from the fluid into the wall (HbsphBoxSurface of the open box). */
PetscReal HbsphTankWallSurface(const HbsphTank *t, const PetscReal *x, PetscReal *normal);
/* False once a fluid particle at x is inside a wall (the floor slab, or a side wall below its top) or below
   the floor's level (through or around the walls). */
PetscBool HbsphTankFluidInside(const HbsphTank *t, const PetscReal *x);
/* What the tank scenes share, for a scene whose context begins with its HbsphTank: its particles, wall
   surface and inside test; gravity, no periodic direction, every term on (free surface and shifting
   included), and no steady criterion unless -steady_tol is given. */
PetscErrorCode HbsphTankSceneSetUp(HbsphSim sim, HbsphScene *scene);
/* The decomposition's box: the tank with its walls, up to `top` (the highest the fluid may get). */
void HbsphTankDomain(const HbsphTank *t, PetscReal top, PetscReal lo[], PetscReal hi[]);
/* Whether the block lies inside the tank and clear of its walls; if not, `why` says where it does not
   (for the scene's message, which names its options). */
PetscBool HbsphTankBlockFits(const HbsphTank *t, char why[], size_t len);
/* Whether x lies in the block. */
PetscBool HbsphTankInBlock(const HbsphTank *t, const PetscReal *x);
