/* Reference data from CSV files (Ghia et al., Martin & Moyce, ...): blank lines and lines starting with #
   are skipped, the first other line must begin with the header, every later one is a row for the scene's
   parser. Rank 0 reads; the outcome and the rows are broadcast, so every rank refuses a bad file with the
   same message, naming the option. */
#include <hbsph/reference.h>
#include <string.h>

#define REFERENCE_MAX_FIELDS 16

PetscErrorCode HbsphReferenceRead(HbsphSim sim, const char option[], const char file[], const char header[], const char rowform[], PetscInt ncols, HbsphReferenceRowFn parse, PetscInt *n, PetscReal **rows)
{
  PetscInt   cnt = 0, cap = 0, bad_line = 0;
  int        status = 0; /* 0 fine, 1 cannot open, 2 bad header, 3 bad row, 4 empty */
  PetscReal *buf    = NULL;

  PetscFunctionBeginUser;
  if (sim->rank == 0) {
    FILE *fp = fopen(file, "r");
    char  line[1024];
    if (!fp) status = 1;
    else {
      PetscInt  lineno = 0;
      PetscBool have_header = PETSC_FALSE;
      while (fgets(line, sizeof(line), fp)) {
        char *c = line, *field[REFERENCE_MAX_FIELDS];
        int   nf = 0, ok;
        lineno++;
        while (*c == ' ' || *c == '\t') c++;
        if (*c == '#' || *c == '\n' || *c == '\r' || *c == 0) continue;
        if (!have_header) {
          if (strncmp(c, header, strlen(header))) {
            status   = 2;
            bad_line = lineno;
            break;
          }
          have_header = PETSC_TRUE;
          continue;
        }
        c[strcspn(c, "\r\n")] = 0;
        field[nf++]           = c;
        for (char *p = c; *p; p++)
          if (*p == ',') {
            *p = 0;
            if (nf == REFERENCE_MAX_FIELDS) {
              nf++; /* too many: not a row */
              break;
            }
            field[nf++] = p + 1;
          }
        if (cnt + 1 > cap) {
          cap = PetscMax(64, 2 * cap);
          PetscCall(PetscRealloc(ncols * cap * sizeof(PetscReal), &buf));
        }
        ok = nf <= REFERENCE_MAX_FIELDS ? parse(field, nf, &buf[ncols * cnt]) : -1;
        if (ok < 0) {
          status   = 3;
          bad_line = lineno;
          break;
        }
        cnt += ok;
      }
      fclose(fp);
      if (!status && !cnt) status = 4;
    }
  }
  {
    PetscInt64 msg[3] = {status, bad_line, cnt};
    PetscCallMPI(MPI_Bcast(msg, 3, MPIU_INT64, 0, sim->comm));
    status   = (int)msg[0];
    bad_line = (PetscInt)msg[1];
    cnt      = (PetscInt)msg[2];
  }
  if (status) PetscCall(PetscFree(buf));
  PetscCheck(status != 1, sim->comm, PETSC_ERR_USER_INPUT, "%s %s cannot be read", option, file);
  PetscCheck(status != 2, sim->comm, PETSC_ERR_USER_INPUT, "%s %s: line %" PetscInt_FMT " is not the header %s", option, file, bad_line, header);
  PetscCheck(status != 3, sim->comm, PETSC_ERR_USER_INPUT, "%s %s: line %" PetscInt_FMT " is not %s", option, file, bad_line, rowform);
  PetscCheck(status != 4, sim->comm, PETSC_ERR_USER_INPUT, "%s %s holds no points", option, file);
  if (sim->rank) PetscCall(PetscMalloc1(ncols * cnt, &buf));
  PetscCallMPI(MPI_Bcast(buf, (PetscMPIInt)(ncols * cnt), MPIU_REAL, 0, sim->comm));
  *n    = cnt;
  *rows = buf;
  PetscFunctionReturn(0);
}
