#include <hbsph/particles.h>

/* The table of every per-particle real field: its storage, its block size (0 for a field of an optional
   group this store has not enabled: never allocated) and whether it migrates. */
typedef struct {
  PetscReal **ptr;
  PetscInt    bs;
  PetscBool   migrates;
} FieldEntry;

static PetscInt FieldTable(HbsphParticles *P, FieldEntry *t)
{
  const PetscInt d = P->dim;
  PetscInt       n = 0;
#define F(field, b, m) t[n++] = (FieldEntry){&P->field, (b), (m)}
#define FOPT(group, field, b) t[n++] = (FieldEntry){&P->field, (P->fields & (group)) ? (b) : 0, PETSC_FALSE}
  F(x, d, PETSC_TRUE);
  F(u, d, PETSC_TRUE);
  F(rho, 1, PETSC_TRUE);
  F(mass, 1, PETSC_TRUE);
  F(gid, 1, PETSC_TRUE);
  F(kind, 1, PETSC_TRUE);
  F(du, d, PETSC_TRUE);
  F(p, 1, PETSC_FALSE);
  F(gd, 1, PETSC_FALSE);
  F(mu, 1, PETSC_FALSE);
  F(drho, 1, PETSC_FALSE);
  F(acc, d, PETSC_FALSE);
  F(gradrho, d, PETSC_FALSE);
  F(uold, d, PETSC_FALSE);
  F(xref, d, PETSC_FALSE);
  F(shift, d, PETSC_FALSE);
  F(av, d, PETSC_FALSE);
  F(vol, 1, PETSC_FALSE);
  F(prho2, 1, PETSC_FALSE);
  F(wdist, 1, PETSC_FALSE);
  F(wnormal, d, PETSC_FALSE);
  F(woffset, 1, PETSC_FALSE);
  F(dr, d, PETSC_FALSE);
  FOPT(HBSPH_FIELDS_OPERATORS, G, d * d);
  FOPT(HBSPH_FIELDS_OPERATORS, R, d * d);
  FOPT(HBSPH_FIELDS_OPERATORS, Gs, d * d);
  FOPT(HBSPH_FIELDS_OPERATORS, mls, HBSPH_MAX_DIM + 1);
  FOPT(HBSPH_FIELDS_OPERATORS, nlap, 1);
  FOPT(HBSPH_FIELDS_OPERATORS, acons, 6);
  FOPT(HBSPH_FIELDS_OPERATORS, s1, d);
  FOPT(HBSPH_FIELDS_FREE_SURFACE, fs, 1);
  FOPT(HBSPH_FIELDS_FREE_SURFACE, fsn, d);
  FOPT(HBSPH_FIELDS_FREE_SURFACE, lambda, 1);
#undef F
#undef FOPT
  return n;
}
#define MAX_FIELDS 48

PetscErrorCode HbsphParticlesCreate(PetscInt dim, HbsphParticles **P)
{
  PetscFunctionBeginUser;
  PetscCheck(dim == 2 || dim == 3, PETSC_COMM_SELF, PETSC_ERR_USER_INPUT, "-dim %" PetscInt_FMT " is not supported: allowed 2 or 3", dim);
  PetscCall(PetscNew(P));
  (*P)->dim = dim;
  PetscCall(HbsphParticlesReserve(*P, 64));
  PetscFunctionReturn(0);
}

/* vol = m/rho and prho2 = p/rho^2 of every local particle (owned and ghosts, from their current rho and
   p), so that the pair loops divide once per particle instead of once per pair. */
void HbsphParticlesComputeVolumes(HbsphParticles *P, PetscBool pressure)
{
  const PetscInt n = P->n_owned + P->n_ghost;

  for (PetscInt i = 0; i < n; i++) P->vol[i] = P->mass[i] / P->rho[i];
  if (pressure)
    for (PetscInt i = 0; i < n; i++) P->prho2[i] = P->p[i] / (P->rho[i] * P->rho[i]);
}

PetscErrorCode HbsphParticlesDestroy(HbsphParticles **P)
{
  FieldEntry t[MAX_FIELDS];
  PetscInt   n;

  PetscFunctionBeginUser;
  if (!*P) PetscFunctionReturn(0);
  n = FieldTable(*P, t);
  for (PetscInt f = 0; f < n; f++) PetscCall(PetscFree(*t[f].ptr));
  PetscCall(PetscFree((*P)->row));
  PetscCall(PetscFree(*P));
  PetscFunctionReturn(0);
}

/* Grow every field to hold at least `capacity` particles (owned + ghosts), keeping the contents. */
PetscErrorCode HbsphParticlesReserve(HbsphParticles *P, PetscInt capacity)
{
  FieldEntry t[MAX_FIELDS];
  PetscInt   n, newcap, used = P->n_owned + P->n_ghost;

  PetscFunctionBeginUser;
  if (capacity <= P->capacity) PetscFunctionReturn(0);
  newcap = PetscMax(capacity, (3 * P->capacity) / 2);
  n      = FieldTable(P, t);
  for (PetscInt f = 0; f < n; f++) {
    PetscReal *a;
    if (!t[f].bs) continue; /* an optional group not enabled */
    PetscCall(PetscCalloc1(newcap * t[f].bs, &a));
    if (*t[f].ptr) PetscCall(PetscArraycpy(a, *t[f].ptr, used * t[f].bs));
    PetscCall(PetscFree(*t[f].ptr));
    *t[f].ptr = a;
  }
  {
    PetscInt *r;
    PetscCall(PetscCalloc1(newcap, &r));
    if (P->row) PetscCall(PetscArraycpy(r, P->row, used));
    PetscCall(PetscFree(P->row));
    P->row = r;
  }
  P->capacity = newcap;
  PetscFunctionReturn(0);
}

/* Allocate the optional field groups `groups` (HbsphFieldGroup bits) at the present capacity, zeroed. */
PetscErrorCode HbsphParticlesEnableFields(HbsphParticles *P, PetscInt groups)
{
  FieldEntry t[MAX_FIELDS];
  PetscInt   n;

  PetscFunctionBeginUser;
  P->fields |= groups;
  n = FieldTable(P, t);
  for (PetscInt f = 0; f < n; f++)
    if (t[f].bs && !*t[f].ptr) PetscCall(PetscCalloc1(P->capacity * t[f].bs, t[f].ptr));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphParticlesRecordSize(const HbsphParticles *P, PetscInt *record)
{
  PetscFunctionBeginUser;
  *record = 3 * P->dim + 4;
  PetscFunctionReturn(0);
}

/* A particle's migrating fields as one record of reals: x, u, rho, mass, gid, kind, du. */
PetscErrorCode HbsphParticlesPack(const HbsphParticles *P, PetscInt i, PetscReal *rec)
{
  const PetscInt d = P->dim;

  PetscFunctionBeginUser;
  for (PetscInt k = 0; k < d; k++) rec[k] = P->x[i * d + k];
  for (PetscInt k = 0; k < d; k++) rec[d + k] = P->u[i * d + k];
  rec[2 * d]     = P->rho[i];
  rec[2 * d + 1] = P->mass[i];
  rec[2 * d + 2] = P->gid[i];
  rec[2 * d + 3] = P->kind[i];
  for (PetscInt k = 0; k < d; k++) rec[2 * d + 4 + k] = P->du[i * d + k];
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphParticlesUnpack(HbsphParticles *P, PetscInt i, const PetscReal *rec)
{
  const PetscInt d = P->dim;

  PetscFunctionBeginUser;
  for (PetscInt k = 0; k < d; k++) P->x[i * d + k] = rec[k];
  for (PetscInt k = 0; k < d; k++) P->u[i * d + k] = rec[d + k];
  P->rho[i]  = rec[2 * d];
  P->mass[i] = rec[2 * d + 1];
  P->gid[i]  = rec[2 * d + 2];
  P->kind[i] = rec[2 * d + 3];
  for (PetscInt k = 0; k < d; k++) P->du[i * d + k] = rec[2 * d + 4 + k];
  PetscFunctionReturn(0);
}

/* Append an owned particle (valid only while there are no ghosts, i.e. during scene set-up). */
PetscErrorCode HbsphParticlesAppend(HbsphParticles *P, const PetscReal *x, const PetscReal *u, PetscReal rho, PetscReal mass, PetscInt64 gid, HbsphKind kind)
{
  const PetscInt d = P->dim, i = P->n_owned;

  PetscFunctionBeginUser;
  PetscCheck(P->n_ghost == 0, PETSC_COMM_SELF, PETSC_ERR_ARG_WRONGSTATE, "Cannot append owned particles while ghosts exist");
  PetscCall(HbsphParticlesReserve(P, i + 1));
  for (PetscInt k = 0; k < d; k++) {
    P->x[i * d + k] = x[k];
    P->u[i * d + k]  = u ? u[k] : 0.0;
    P->du[i * d + k] = 0.0;
  }
  P->rho[i]  = rho;
  P->mass[i] = mass;
  P->gid[i]  = (PetscReal)gid;
  P->kind[i] = (PetscReal)kind;
  P->n_owned++;
  PetscFunctionReturn(0);
}

/* n_fluid from the ordering invariant (fluid first); checks the invariant. */
PetscErrorCode HbsphParticlesCountFluid(HbsphParticles *P)
{
  PetscInt nf = 0;

  PetscFunctionBeginUser;
  while (nf < P->n_owned && HbsphIsFluid(P, nf)) nf++;
  for (PetscInt i = nf; i < P->n_owned; i++) PetscCheck(!HbsphIsFluid(P, i), PETSC_COMM_SELF, PETSC_ERR_PLIB, "Owned particles are not ordered fluid first");
  P->n_fluid = nf;
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphParticlesGlobalCounts(const HbsphParticles *P, MPI_Comm comm, PetscInt64 *n_fluid, PetscInt64 *n_total)
{
  PetscInt64 loc[2] = {P->n_fluid, P->n_owned}, glob[2];

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Allreduce(loc, glob, 2, MPIU_INT64, MPI_SUM, comm));
  if (n_fluid) *n_fluid = glob[0];
  if (n_total) *n_total = glob[1];
  PetscFunctionReturn(0);
}
