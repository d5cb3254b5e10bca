/* Options files that include others, resolved relative to the file that includes them.

   PETSc resolves an -options_file line inside an options file relative to the working directory, so
   inputs/solver-picard.opts (which starts from poiseuille.opts) works only when run from the directory the
   include was written for. hbsph therefore expands every -options_file of its command line itself, before
   PetscInitialize, into the options the files hold, in place (later options still override earlier ones,
   exactly as PETSc orders them), and resolves an included file first next to the file that includes it,
   then in the working directory (so includes written relative to the source tree keep working). The files
   are read with PETSc's grammar (PetscOptionsInsertFile): '#' starts a comment, one "-key [value]" per
   line; ${NAME} in a file name is the environment variable NAME and a leading ~/ is $HOME. YAML files
   (.yml, .yaml, name:yaml) are left to PETSc; "alias" lines are refused (an alias cannot be passed on a
   command line).

   Collective on MPI_COMM_WORLD, run after MPI_Init and before PetscInitialize: rank 0 reads the files and
   every rank receives the same argument list (or the same refusal), so no rank waits for another. */
#include <hbsph/errors.h>
#include <ctype.h>
#include <errno.h>
#include <libgen.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

#define MAX_DEPTH 16

typedef struct {
  char  **tok;
  int     n, cap;
  char   *err; /* the refusal, without "hbsph: error: " */
  size_t  errlen;
} Args;

static int Fail(Args *a, const char *fmt, ...)
{
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(a->err, a->errlen, fmt, ap);
  va_end(ap);
  return 1;
}

static int Push(Args *a, const char *s)
{
  if (a->n == a->cap) {
    char **t = (char **)realloc(a->tok, (size_t)(a->cap ? 2 * a->cap : 64) * sizeof(char *));
    if (!t) return Fail(a, "out of memory reading the options files");
    a->tok = t;
    a->cap = a->cap ? 2 * a->cap : 64;
  }
  if (!(a->tok[a->n] = strdup(s))) return Fail(a, "out of memory reading the options files");
  a->n++;
  return 0;
}

/* PETSc's key test (PetscOptionsValidKey): '-' (or "--") then a letter, and not a number such as -inf. */
static int IsKey(const char *s)
{
  char *end;
  if (!s || s[0] != '-') return 0;
  if (s[1] == '-') s++;
  if (!isalpha((unsigned char)s[1])) return 0;
  (void)strtod(s, &end);
  if (end != s && !(*end == '_' || isalnum((unsigned char)*end))) return 0;
  return 1;
}

static int IsYaml(const char *name)
{
  const size_t n = strlen(name);
  return (n > 4 && !strcmp(name + n - 4, ".yml")) || (n > 5 && (!strcmp(name + n - 5, ".yaml") || !strcmp(name + n - 5, ":yaml")));
}

/* ${NAME} -> getenv(NAME) (empty if unset), leading ~/ -> $HOME/. */
static int ExpandName(Args *a, const char *in, char *out, size_t len)
{
  size_t o = 0;
  if (in[0] == '~' && in[1] == '/') {
    const char *home = getenv("HOME");
    o = (size_t)snprintf(out, len, "%s", home ? home : "");
    in++;
  }
  while (*in && o + 1 < len) {
    if (in[0] == '$' && in[1] == '{') {
      const char *close = strchr(in, '}');
      char        var[256];
      if (!close || (size_t)(close - in - 2) >= sizeof(var)) return Fail(a, "-options_file %s: unterminated ${...} in the file name", in);
      memcpy(var, in + 2, (size_t)(close - in - 2));
      var[close - in - 2] = 0;
      const char *v       = getenv(var);
      o += (size_t)snprintf(out + o, len - o, "%s", v ? v : "");
      in = close + 1;
    } else out[o++] = *in++;
  }
  if (*in || o >= len) return Fail(a, "-options_file %.60s...: the file name is longer than %zu characters", in, len - 1);
  out[o] = 0;
  return 0;
}

static int Readable(const char *path, int *is_dir)
{
  struct stat st;
  if (stat(path, &st)) return 0;
  *is_dir = S_ISDIR(st.st_mode);
  return 1;
}

static int ExpandFile(Args *a, const char *given, const char *includer, int line_no, int depth);

/* One -options_file: resolve it (relative to the including file first, when there is one) and expand it. */
static int IncludeFile(Args *a, const char *given, const char *includer, int line_no, int depth)
{
  char name[PETSC_MAX_PATH_LEN], path[PETSC_MAX_PATH_LEN], where[PETSC_MAX_PATH_LEN + 64] = "";
  int  is_dir = 0, found = 0;

  if (ExpandName(a, given, name, sizeof(name))) return 1;
  if (includer) snprintf(where, sizeof(where), " (line %d of %s)", line_no, includer);
  if (depth > MAX_DEPTH) return Fail(a, "-options_file %s%s: options files nested deeper than %d (does a file include itself?)", given, where, MAX_DEPTH);
  if (includer && name[0] != '/') {
    char dir[PETSC_MAX_PATH_LEN];
    snprintf(dir, sizeof(dir), "%s", includer);
    if (snprintf(path, sizeof(path), "%s/%s", dirname(dir), name) < (int)sizeof(path) && Readable(path, &is_dir)) found = 1;
  }
  if (!found) {
    snprintf(path, sizeof(path), "%s", name);
    found = Readable(path, &is_dir);
  }
  if (!found) {
    if (includer) {
      char dir[PETSC_MAX_PATH_LEN];
      snprintf(dir, sizeof(dir), "%s", includer);
      return Fail(a, "-options_file %s%s: cannot be read: neither %s/%s nor %s exists", given, where, dirname(dir), name, name);
    }
    return Fail(a, "-options_file %s: cannot be read (%s)", given, strerror(ENOENT));
  }
  if (is_dir) return Fail(a, "-options_file %s%s: is a directory, not an options file", given, where);
  if (IsYaml(path)) return Push(a, "-options_file") || Push(a, path); /* PETSc reads YAML itself */
  return ExpandFile(a, path, includer, line_no, depth);
}

static int ExpandFile(Args *a, const char *path, const char *includer, int line_no, int depth)
{
  FILE  *fp = fopen(path, "r");
  char  *line = NULL;
  size_t cap  = 0;
  int    no   = 0, rc = 0;

  if (!fp) return Fail(a, "-options_file %s: cannot be read (%s)", path, strerror(errno));
  while (!rc && getline(&line, &cap, fp) >= 0) {
    char *tok[3] = {NULL, NULL, NULL}, *save = NULL, *c;
    int   nt     = 0;
    no++;
    if ((c = strchr(line, '#'))) *c = 0;
    for (c = line; *c; c++)
      if (*c == '\t' || *c == '\r' || *c == '\n') *c = ' ';
    for (char *t = strtok_r(line, " ", &save); t; t = strtok_r(NULL, " ", &save)) {
      if (nt == 3) break;
      tok[nt++] = t;
    }
    if (!nt) continue;
    if (!IsKey(tok[0])) {
      if (!strcasecmp(tok[0], "alias")) rc = Fail(a, "-options_file %s line %d: alias lines are not supported (give the option its own name)", path, no);
      else rc = Fail(a, "-options_file %s line %d: %.60s is not an option (options start with - and a letter)", path, no, tok[0]);
    } else if (tok[2]) rc = Fail(a, "-options_file %s line %d: one option and its value per line (extra %.60s)", path, no, tok[2]);
    else if (tok[1] && IsKey(tok[1])) rc = Fail(a, "-options_file %s line %d: one option per line (%s %s)", path, no, tok[0], tok[1]);
    else if (!strcasecmp(tok[0], "-options_file")) {
      if (!tok[1]) rc = Fail(a, "-options_file (line %d of %s): needs a file name", no, path);
      else rc = IncludeFile(a, tok[1], path, no, depth + 1);
    } else {
      rc = Push(a, tok[0]);
      if (!rc && tok[1]) rc = Push(a, tok[1]);
    }
  }
  (void)includer;
  (void)line_no;
  free(line);
  fclose(fp);
  return rc;
}

/* The command line with every -options_file replaced by what it holds, as PetscOptionsInsertArgs walks it. */
static int ExpandArgs(Args *a, int argc, char **argv)
{
  if (Push(a, argv[0])) return 1;
  for (int i = 1; i < argc;) {
    if (!IsKey(argv[i])) { /* PETSc ignores stray words */
      if (Push(a, argv[i])) return 1;
      i++;
    } else if (!strcasecmp(argv[i], "-options_file")) {
      if (i + 1 >= argc || argv[i + 1][0] == '-' || !argv[i + 1][0]) return Fail(a, "-options_file: needs a file name");
      if (IncludeFile(a, argv[i + 1], NULL, 0, 0)) return 1;
      i += 2;
    } else {
      if (Push(a, argv[i])) return 1;
      i++;
    }
  }
  return 0;
}

int HbsphOptionsFilesExpand(int argc, char **argv, int *nargc, char ***nargv, char *err, size_t errlen)
{
  int    rank, status = 0, len = 0;
  char  *packed = NULL;
  Args   a      = {NULL, 0, 0, err, errlen};

  err[0] = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (rank == 0) {
    status = ExpandArgs(&a, argc, argv);
    if (status) len = (int)strlen(err) + 1;
    else {
      size_t total = 0;
      for (int k = 0; k < a.n; k++) total += strlen(a.tok[k]) + 1;
      if (total > (size_t)1 << 30) status = Fail(&a, "the options files hold more than 1 GB of options");
      else {
        packed = (char *)malloc(total ? total : 1);
        if (!packed) status = Fail(&a, "out of memory reading the options files");
        else {
          char *p = packed;
          for (int k = 0; k < a.n; k++) p = stpcpy(p, a.tok[k]) + 1;
          len = (int)total;
        }
      }
      if (status) len = (int)strlen(err) + 1;
    }
  }
  MPI_Bcast(&status, 1, MPI_INT, 0, MPI_COMM_WORLD);
  MPI_Bcast(&len, 1, MPI_INT, 0, MPI_COMM_WORLD);
  if (status) {
    MPI_Bcast(err, (int)errlen, MPI_CHAR, 0, MPI_COMM_WORLD);
  } else {
    if (rank) packed = (char *)malloc((size_t)len + 1);
    MPI_Bcast(packed, len, MPI_CHAR, 0, MPI_COMM_WORLD);
    if (rank) {
      for (int off = 0; off < len; off += (int)strlen(packed + off) + 1)
        if (Push(&a, packed + off)) break;
    }
  }
  free(packed);
  if (status) {
    for (int k = 0; k < a.n; k++) free(a.tok[k]);
    free(a.tok);
    *nargc = 0;
    *nargv = NULL;
    return status;
  }
  if (Push(&a, "")) return 1; /* room for argv[argc] = NULL */
  free(a.tok[a.n - 1]);
  a.tok[a.n - 1] = NULL;
  *nargc         = a.n - 1;
  *nargv         = a.tok;
  return 0;
}

void HbsphOptionsFilesFree(int argc, char **argv)
{
  if (!argv) return;
  for (int k = 0; k < argc; k++) free(argv[k]);
  free(argv);
}
