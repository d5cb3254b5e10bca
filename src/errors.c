/* One clean line for bad input, PETSc's full trace for everything else.

   PETSc prints every error through its error handler as it travels up the stack, on every rank, and an
   error that reaches main() calls MPI_Abort (the Open MPI banner). hbsph pushes its own handler: an error
   that may be bad input (PETSC_ERR_USER_INPUT raised by hbsph; or an argument error raised by PETSc while
   it reads options, during the input phase) is recorded instead of printed; any other error goes straight
   to PetscTraceBackErrorHandler, as before. main() does not use PetscCall: HbsphEnd() receives the error
   code and decides. A refusal becomes one line on rank 0,
       hbsph: error: <option> <value>: <what is allowed>
   and the same exit code on every rank; a recorded error that turns out not to be bad input is replayed
   through PetscTraceBackErrorHandler (the trace PETSc would have printed) and aborts as PETSc does.

   Every check that may refuse is collective: options are the same on every rank, and what only one rank
   can see (a file) is decided there and broadcast before the check. The exit agreement is a nonblocking
   reduction on a communicator of its own; a refusing rank that is not joined within HBSPH_AGREE_TIMEOUT
   seconds (default 30: another rank is stuck in a collective the refusing rank left) prints its line and
   aborts, so a refusal never hangs.

   Known option names, for the misspelling hint and the check that a value was given: during the input
   phase hbsph turns on PETSc's -help output and collects it through PetscHelpPrintf (printing nothing
   unless the user asked for -help), so every option that hbsph's and PETSc's options functions read is
   known, with whether it takes a value, without a list kept by hand. */
#include <hbsph/errors.h>
#include <hbsph/hbsph.h> /* HbsphSignalPending */
#include <ctype.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

typedef struct {
  int            line;
  const char    *func, *file;
  PetscErrorCode n;
  PetscErrorType p;
  char           mess[512];
} Frame;

typedef struct {
  char      name[128];
  PetscBool takes_value;
} Known;

#define MAX_FRAMES 64

static struct {
  int       argc;
  char    **argv;
  MPI_Comm  comm;         /* for the exit agreement only */
  PetscBool user_help;    /* -help given on the command line */
  PetscBool input;        /* in the input phase */
  PetscBool harvesting;   /* PetscHelpPrintf and PetscVFPrintf are ours */
  PetscBool in_flist;     /* inside the pieces of one PetscFunctionListPrintTypes line */
  char     *deferred;     /* PETSc's deprecation warnings of the input phase, printed once it passed */
  size_t    ndeferred;
  PetscBool recording;    /* an error is being recorded instead of printed */
  PetscBool input_at_error;
  PetscBool trial, trial_at_error; /* a trial of the solver options (HbsphErrorsTrialBegin) */
  Frame     frames[MAX_FRAMES];
  int       nframes;
  char      last_help[128], last_help_at_error[128];
  Known    *known;
  int       nknown, capknown;
  PetscErrorCode (*help_printf)(MPI_Comm, const char[], ...);
  PetscErrorCode (*vfprintf)(FILE *, const char[], va_list);
} E;

/* --- known options ------------------------------------------------------------------------------ */

static void AddKnown(const char *name, size_t len, PetscBool takes_value)
{
  if (len >= sizeof(E.known[0].name)) return;
  for (int k = 0; k < E.nknown; k++)
    if (!strncmp(E.known[k].name, name, len) && !E.known[k].name[len]) {
      E.known[k].takes_value = (PetscBool)(E.known[k].takes_value || takes_value);
      return;
    }
  if (E.nknown == E.capknown) {
    Known *k = (Known *)realloc(E.known, (size_t)(E.capknown ? 2 * E.capknown : 256) * sizeof(Known));
    if (!k) return;
    E.known    = k;
    E.capknown = E.capknown ? 2 * E.capknown : 256;
  }
  memcpy(E.known[E.nknown].name, name, len);
  E.known[E.nknown].name[len]   = 0;
  E.known[E.nknown].takes_value = takes_value;
  E.nknown++;
}

/* PETSc's help lines for an option look like "  -name <now 2 : formerly 2>: text" (takes a value),
   "  -name: <FALSE : FALSE> text" (a flag) or "  -name ascii[:...]: text" (a viewer). */
static void HarvestLine(const char *s)
{
  while (*s == ' ') s++;
  if (s[0] != '-' || !isalpha((unsigned char)s[1])) return;
  const char *e = s + 1;
  while (isalnum((unsigned char)*e) || *e == '_') e++;
  AddKnown(s, (size_t)(e - s), (PetscBool)(e[0] == ' ' && e[1] == '<'));
  if ((size_t)(e - s) < sizeof(E.last_help)) {
    memcpy(E.last_help, s, (size_t)(e - s));
    E.last_help[e - s] = 0;
  }
}

static PetscErrorCode HelpCollect(MPI_Comm comm, const char format[], ...)
{
  char    buf[8192];
  size_t  len;
  va_list ap;

  va_start(ap, format);
  (void)PetscVSNPrintf(buf, sizeof(buf), format, &len, ap);
  va_end(ap);
  for (char *line = buf, *nl; line && *line; line = nl ? nl + 1 : NULL) {
    if ((nl = strchr(line, '\n'))) *nl = 0;
    HarvestLine(line);
  }
  if (E.user_help) {
    /* the user asked for -help: print it as PETSc would */
    va_start(ap, format);
    (void)PetscVSNPrintf(buf, sizeof(buf), format, &len, ap);
    va_end(ap);
    return (*E.help_printf)(comm, "%s", buf);
  }
  return 0;
}

/* The help of a PetscOptionsFList option does not go through PetscHelpPrintf: PetscFunctionListPrintTypes
   writes it with PetscFPrintf, in pieces, the first with this format and the last ending the line (rank 0
   only). Those pieces are collected and swallowed; everything else is printed as usual. */
static PetscErrorCode FilteredVFPrintf(FILE *fd, const char format[], va_list ap)
{
  static const char flist_format[] = "  %s%s <now %s : formerly %s>: %s (one of)";

  if (E.trial && fd == PETSC_STDOUT) return 0; /* the trial solve is not part of the run: its monitors and views print nothing */

  if (!E.in_flist && !strcmp(format, flist_format)) {
    char    buf[1024];
    size_t  len;
    va_list aq;
    va_copy(aq, ap);
    (void)PetscVSNPrintf(buf, sizeof(buf), format, &len, aq);
    va_end(aq);
    HarvestLine(buf);
    E.in_flist = PETSC_TRUE;
  }
  if (E.in_flist) {
    if (strchr(format, '\n')) E.in_flist = PETSC_FALSE;
    if (!E.user_help) return 0;
  }
  {
    /* a deprecation warning waits for the end of the input phase: a refused run prints only its line */
    static const char dep[] = "** PETSc DEPRECATION WARNING **";
    char              buf[2048];
    size_t            len;
    va_list           aq;
    va_copy(aq, ap);
    (void)PetscVSNPrintf(buf, sizeof(buf), format, &len, aq);
    va_end(aq);
    if (!strncmp(buf, dep, sizeof(dep) - 1)) {
      const size_t l = strlen(buf);
      char        *d = (char *)realloc(E.deferred, E.ndeferred + l + 1);
      if (d) {
        memcpy(d + E.ndeferred, buf, l + 1);
        E.deferred = d;
        E.ndeferred += l;
      }
      return 0;
    }
  }
  return (*E.vfprintf)(fd, format, ap);
}

PetscBool HbsphOptionKnown(const char name[], PetscBool *takes_value)
{
  for (int k = 0; k < E.nknown; k++)
    if (!strcmp(E.known[k].name, name)) {
      if (takes_value) *takes_value = E.known[k].takes_value;
      return PETSC_TRUE;
    }
  if (takes_value) *takes_value = PETSC_FALSE;
  return PETSC_FALSE;
}

/* Optimal string alignment distance (Levenshtein with adjacent transpositions). */
static int Distance(const char *a, const char *b)
{
  const int la = (int)strlen(a), lb = (int)strlen(b);
  int       d[130][130];
  if (la > 128 || lb > 128) return 1 << 20;
  for (int i = 0; i <= la; i++) d[i][0] = i;
  for (int j = 0; j <= lb; j++) d[0][j] = j;
  for (int i = 1; i <= la; i++)
    for (int j = 1; j <= lb; j++) {
      const int c = a[i - 1] == b[j - 1] ? 0 : 1;
      int       v = PetscMin(d[i - 1][j] + 1, PetscMin(d[i][j - 1] + 1, d[i - 1][j - 1] + c));
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) v = PetscMin(v, d[i - 2][j - 2] + 1);
      d[i][j] = v;
    }
  return d[la][lb];
}

const char *HbsphOptionNearest(const char name[])
{
  const int   len  = (int)strlen(name);
  const int   tol  = len <= 4 ? 1 : (len <= 12 ? 2 : 3);
  int         best = 1 << 20;
  const char *hit  = NULL;
  for (int k = 0; k < E.nknown; k++) {
    const int dist = Distance(name, E.known[k].name);
    if (dist < best) {
      best = dist;
      hit  = E.known[k].name;
    }
  }
  return best <= tol ? hit : NULL;
}

/* --- the handler -------------------------------------------------------------------------------- */

static PetscBool MayBeInput(PetscErrorCode n)
{
  switch (n) {
  case PETSC_ERR_USER_INPUT:
  case PETSC_ERR_ARG_OUTOFRANGE:
  case PETSC_ERR_ARG_WRONG:
  case PETSC_ERR_ARG_UNKNOWN_TYPE:
  case PETSC_ERR_ARG_INCOMP:
  case PETSC_ERR_USER:
  case PETSC_ERR_SUP:
  case PETSC_ERR_FILE_OPEN:
    return PETSC_TRUE;
  default:
    return PETSC_FALSE;
  }
}

static PetscBool SolverOptionsGiven(char *buf, size_t len);

/* PETSc crashed (a signal) in the trial solve with solver options of the user's (PETSc 3.18 does with,
   e.g., -snes_fd_color or -snes_convergence_estimate here): that is the options' fault, refused in one
   line, printed by rank 0, or by another crashing rank that rank 0's abort has not stopped within 10 s;
   the job ends with MPI_Abort (a signal leaves no way back to HbsphEnd). */
static PetscErrorCode TrialSignal(int sig, void *ctx)
{
  char        given[256];
  PetscMPIInt rank = 0;

  if (!SolverOptionsGiven(given, sizeof(given))) return PetscSignalHandlerDefault(sig, ctx); /* ours: the full report */
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (rank) { /* rank 0's abort arrives as SIGTERM, which hbsph catches (HbsphSignalsInstall): then go quietly */
    for (int k = 0; k < 100 && !HbsphSignalPending(); k++) usleep(100000);
    if (HbsphSignalPending()) _exit(HBSPH_EXIT_REFUSED);
  }
  fprintf(stderr, "hbsph: error: the solver options given (%s) crash PETSc in a trial solve on the initial state (signal %d): change or remove them\n", given, sig);
  fflush(stderr);
  MPI_Abort(MPI_COMM_WORLD, HBSPH_EXIT_REFUSED);
  return 0;
}

static PetscErrorCode Handler(MPI_Comm comm, int line, const char *func, const char *file, PetscErrorCode n, PetscErrorType p, const char *mess, void *ctx)
{
  if (p == PETSC_ERROR_INITIAL) {
    E.recording = (PetscBool)(n == PETSC_ERR_USER_INPUT || (E.input && MayBeInput(n)) || (E.trial && n != PETSC_ERR_SIG));
    E.nframes   = 0;
    if (E.recording) {
      E.input_at_error = E.input;
      E.trial_at_error = E.trial;
      memcpy(E.last_help_at_error, E.last_help, sizeof(E.last_help));
    }
  }
  if (!E.recording) return PetscTraceBackErrorHandler(comm, line, func, file, n, p, mess, ctx);
  if (E.nframes < MAX_FRAMES) {
    Frame *f = &E.frames[E.nframes++];
    f->line  = line;
    f->func  = func;
    f->file  = file;
    f->n     = n;
    f->p     = p;
    snprintf(f->mess, sizeof(f->mess), "%s", mess ? mess : "");
  }
  return n;
}

/* The PETSc solver options the user gave (-snes_*, -ksp_*, -pc_*, -mat_*, -mg_*), listed into buf. */
static PetscBool SolverOptionsGiven(char *buf, size_t len)
{
  static const char *const prefixes[] = {"-snes_", "-ksp_", "-pc_", "-mat_", "-mg_"};
  char                    *all = NULL, *save = NULL;
  PetscBool                any = PETSC_FALSE, prev_ours = PETSC_FALSE;
  size_t                   o   = 0;

  if (buf && len) buf[0] = 0;
  if (PetscOptionsGetAll(NULL, &all) || !all) return PETSC_FALSE;
  for (char *t = strtok_r(all, " ", &save); t; t = strtok_r(NULL, " ", &save)) {
    PetscBool key = PETSC_FALSE, ours = PETSC_FALSE;
    (void)PetscOptionsValidKey(t, &key);
    if (!key) { /* the value of the option before */
      if (buf && prev_ours && o + strlen(t) + 2 < len) o += (size_t)snprintf(buf + o, len - o, " %.40s", t);
      prev_ours = PETSC_FALSE;
      continue;
    }
    for (size_t k = 0; k < sizeof(prefixes) / sizeof(prefixes[0]); k++) ours = (PetscBool)(ours || !strncmp(t, prefixes[k], strlen(prefixes[k])));
    prev_ours = ours;
    if (!ours) continue;
    any = PETSC_TRUE;
    if (buf && o + strlen(t) + 3 < len) o += (size_t)snprintf(buf + o, len - o, "%s%s", o ? ", " : "", t);
  }
  (void)PetscFree(all);
  return any;
}

/* The error came from PETSc's options functions (a value it cannot take). */
static PetscBool IsOptionsError(void)
{
  for (int k = 0; k < E.nframes; k++) {
    const char *f = E.frames[k].func ? E.frames[k].func : "";
    if (!strncmp(f, "PetscOptions", 12) || strstr(f, "FromOptions")) return PETSC_TRUE;
  }
  return PETSC_FALSE;
}

/* Bad input: hbsph said so, or PETSc refused an argument while reading options in the input phase. */
static PetscBool IsRefusal(void)
{
  if (!E.recording || !E.nframes) return PETSC_FALSE;
  if (E.frames[0].n == PETSC_ERR_USER_INPUT) return PETSC_TRUE;
  if (E.input_at_error && MayBeInput(E.frames[0].n) && IsOptionsError()) return PETSC_TRUE;
  /* a failure in the trial solve is the user's solver options' if there are any, else it is ours */
  return (PetscBool)(E.trial_at_error && SolverOptionsGiven(NULL, 0));
}

/* --- the line ----------------------------------------------------------------------------------- */

/* The value of an option as the user typed it (NULL if not given or given without a value), shortened. */
static const char *RawValue(const char *opt, PetscBool *given, char *buf, size_t len)
{
  const char *v = NULL;
  PetscBool   set = PETSC_FALSE;
  if (PetscOptionsFindPair(NULL, NULL, opt, &v, &set) || !set) {
    *given = PETSC_FALSE;
    return NULL;
  }
  *given = PETSC_TRUE;
  if (!v) return NULL;
  if (strlen(v) > 160) snprintf(buf, len, "%.40s... (%zu characters)", v, strlen(v));
  else snprintf(buf, len, "%s", v);
  return buf;
}

/* An option of the database whose value is the word w (the one PETSc's message quotes). */
static const char *OptionWithValue(const char *w)
{
  static char name[256];
  const char *hit = NULL;

  /* PetscOptionsGetAll gives every option as "-name value -name value ..."; prefer the one PETSc's help
     listed last before the error (the one being read) when several have this value */
  {
    char *all = NULL;
    if (PetscOptionsGetAll(NULL, &all) || !all) return NULL;
    char *save = NULL, *prev = NULL;
    for (char *t = strtok_r(all, " ", &save); t; t = strtok_r(NULL, " ", &save)) {
      if (prev && prev[0] == '-' && !strcmp(t, w)) {
        PetscBool match_last = (PetscBool)!strcmp(prev, E.last_help_at_error);
        if (!hit || match_last) {
          snprintf(name, sizeof(name), "%s", prev);
          hit = name;
        }
      }
      prev = t;
    }
    (void)PetscFree(all);
  }
  return hit;
}

/* PETSc's %g writes inf and nan as "inf." and "nan.": drop the dot. */
static void DropDot(char *s, const char *word)
{
  const size_t l = strlen(word);
  for (char *c = s; (c = strstr(c, word));) {
    if (!isalnum((unsigned char)c[l])) memmove(c + l - 1, c + l, strlen(c + l) + 1);
    c += l - 1;
  }
}

static void OneLine(char *s)
{
  for (char *c = s; *c; c++)
    if (*c == '\n' || *c == '\r' || *c == '\t') *c = ' ';
  DropDot(s, "inf.");
  DropDot(s, "nan.");
  /* and integral values as "1.": drop the dot that ends a number, one whose digits follow no letter, '_',
     '/' or '.' and are followed by no letter, digit, '_' or '/' (so file names such as run1.csv are kept) */
  for (char *c = s + 1; *c; c++) {
    const unsigned char next = (unsigned char)c[1];
    char               *b    = c;
    if (*c != '.' || !isdigit((unsigned char)c[-1]) || isalnum(next) || next == '_' || next == '/') continue;
    while (b > s && isdigit((unsigned char)b[-1])) b--;
    if (b > s && (isalpha((unsigned char)b[-1]) || b[-1] == '_' || b[-1] == '/' || b[-1] == '.')) continue;
    memmove(c, c + 1, strlen(c + 1) + 1);
  }
  /* collapse runs of spaces and trim */
  char *w = s;
  for (char *r = s; *r; r++)
    if (!(*r == ' ' && (w == s || w[-1] == ' '))) *w++ = *r;
  while (w > s && w[-1] == ' ') w--;
  *w = 0;
}

/* hbsph's own checks read "<option> <value> is <phrase>: <allowed>" (the form every check in sim.c and
   the scenes uses): "<option> <raw value>: <allowed>", the phrase kept unless it is "out of range". */
static void ComposeHbsph(const char *m, char *out, size_t len)
{
  char        opt[128], val[256], raw[256];
  const char *is, *colon, *rv;
  PetscBool   given;

  if (m[0] != '-' || sscanf(m, "%127s", opt) != 1 || !(is = strstr(m, " is ")) || !(colon = strstr(is, ": ")) || is <= m + strlen(opt)) {
    snprintf(out, len, "%s", m);
    return;
  }
  snprintf(val, sizeof(val), "%.*s", (int)PetscMin((size_t)(is - m) - strlen(opt) - 1, sizeof(val) - 1), m + strlen(opt) + 1);
  if (strchr(val, ' ') || strchr(val, ':')) { /* not the "<option> <value> is" form */
    snprintf(out, len, "%s", m);
    return;
  }
  rv = RawValue(opt, &given, raw, sizeof(raw));
  if (given) snprintf(val, sizeof(val), "%s", rv ? rv : "(no value)");
  {
    char phrase[128];
    snprintf(phrase, sizeof(phrase), "%.*s", (int)PetscMin((size_t)(colon - is - 4), sizeof(phrase) - 1), is + 4);
    if (!strcmp(phrase, "out of range")) snprintf(out, len, "%s %s: %s", opt, val, colon + 2);
    else snprintf(out, len, "%s %s: %s; %s", opt, val, phrase, colon + 2);
  }
}

/* A PETSc message about an option it was reading: name the option and say what is allowed. */
static void ComposePetsc(const char *m, char *out, size_t len)
{
  char        w1[256] = "", w2[256] = "", what[640], raw[256];
  const char *opt = NULL, *rv;
  PetscBool   given;
  static char optbuf[128];

  snprintf(what, sizeof(what), "%s", m);
  if (sscanf(m, "Input string %255s has no numeric value", w1) == 1) snprintf(what, sizeof(what), "not a number");
  else if (sscanf(m, "Input string %255s has no integer value", w1) == 1) snprintf(what, sizeof(what), "not an integer (digits only, no . or e)");
  else if (sscanf(m, "Unknown logical value: %255s", w1) == 1) snprintf(what, sizeof(what), "allowed true or false (or 1, 0, yes, no, on, off)");
  else if (sscanf(m, "Unknown option %255s for %127s", w1, optbuf) == 2) {
    const char *list = strstr(m, "Available options:");
    size_t      l    = strlen(optbuf);
    if (l && optbuf[l - 1] == '.') optbuf[l - 1] = 0;
    opt = optbuf;
    snprintf(what, sizeof(what), "allowed%s", list ? list + strlen("Available options:") : " (see -help)");
  } else if (!strncmp(m, "Unable to find requested ", 25) && strstr(m, " type ")) {
    const char *t = strstr(m, " type "), *last = strrchr(m, ' ');
    snprintf(w2, sizeof(w2), "%.*s", (int)PetscMin((size_t)(t - m - 25), sizeof(w2) - 1), m + 25);
    snprintf(w1, sizeof(w1), "%s", last + 1);
    snprintf(what, sizeof(what), "not a %s type (see -help for the types)", w2);
  }
  else if (sscanf(m, "Unsupported viewer %255s", w1) == 1) snprintf(what, sizeof(what), "not a viewer (allowed ascii[:file], binary[:file], draw, ...; see -help)");
  if (!opt) {
    /* an option the message names, else the option whose value it quotes, else the option PETSc's help
       listed last before the error (the one being set) if the user gave it */
    char *copy = strdup(m), *save = NULL;
    for (char *t = copy ? strtok_r(copy, " ,.:()'\"", &save) : NULL; t && !opt; t = strtok_r(NULL, " ,.:()'\"", &save)) {
      PetscBool set = PETSC_FALSE;
      if (t[0] == '-' && isalpha((unsigned char)t[1]) && !PetscOptionsHasName(NULL, NULL, t, &set) && set) {
        snprintf(optbuf, sizeof(optbuf), "%s", t);
        opt = optbuf;
      }
    }
    free(copy);
  }
  if (!opt && w1[0]) opt = OptionWithValue(w1);
  if (!opt && E.last_help_at_error[0]) {
    PetscBool set = PETSC_FALSE;
    if (!PetscOptionsHasName(NULL, NULL, E.last_help_at_error, &set) && set) opt = E.last_help_at_error;
  }
  if (!opt) {
    snprintf(out, len, "%s", what);
    return;
  }
  rv = RawValue(opt, &given, raw, sizeof(raw));
  if (rv) snprintf(out, len, "%s %s: %s", opt, rv, what);
  else snprintf(out, len, "%s: %s", opt, what);
}

static void Compose(char *out, size_t len)
{
  char m[640];
  snprintf(m, sizeof(m), "%s", E.frames[0].mess);
  OneLine(m);
  if (E.frames[0].n == PETSC_ERR_USER_INPUT) ComposeHbsph(m, out, len);
  else if (E.trial_at_error && !IsOptionsError()) {
    char given[256];
    (void)SolverOptionsGiven(given, sizeof(given));
    snprintf(out, len, "the implicit viscous solve fails on the initial state with the solver options given (%s): %s", given, m);
  } else ComposePetsc(m, out, len);
  OneLine(out);
}

PetscErrorCode HbsphErrorsTrialBegin(void)
{
  PetscFunctionBeginUser;
  E.trial = PETSC_TRUE;
  PetscCall(PetscPushSignalHandler(TrialSignal, NULL));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphErrorsTrialEnd(void)
{
  PetscFunctionBeginUser;
  E.trial = PETSC_FALSE;
  PetscCall(PetscPopSignalHandler());
  PetscFunctionReturn(0);
}

/* --- start and end ------------------------------------------------------------------------------ */

PetscBool HbsphStart(int *argc, char ***argv, const char help[], int *code)
{
  char           err[2048];
  int            provided, rank;
  PetscErrorCode ierr;

  MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (HbsphOptionsFilesExpand(*argc, *argv, &E.argc, &E.argv, err, sizeof(err))) {
    if (!rank) {
      fprintf(stderr, "hbsph: error: %s\n", err);
      fflush(stderr);
    }
    MPI_Finalize();
    *code = HBSPH_EXIT_REFUSED;
    return PETSC_TRUE;
  }
  ierr = PetscInitialize(&E.argc, &E.argv, NULL, help);
  if (ierr) { /* PETSc has printed why */
    MPI_Abort(MPI_COMM_WORLD, (int)ierr);
    *code = (int)ierr;
    return PETSC_TRUE;
  }
  *argc = E.argc;
  *argv = E.argv;
  MPI_Comm_dup(PETSC_COMM_WORLD, &E.comm);
  (void)PetscOptionsHasHelp(NULL, &E.user_help);
  (void)PetscPushErrorHandler(Handler, NULL);
  E.input         = PETSC_TRUE;
  E.help_printf   = PetscHelpPrintf;
  PetscHelpPrintf = HelpCollect;
  E.vfprintf      = PetscVFPrintf;
  PetscVFPrintf   = FilteredVFPrintf;
  E.harvesting    = PETSC_TRUE;
  if (!E.user_help) (void)PetscOptionsSetValue(NULL, "-help", NULL);
  return PETSC_FALSE;
}

PetscBool HbsphHelpRequested(void)
{
  return E.user_help;
}

PetscErrorCode HbsphErrorsEndInput(void)
{
  PetscFunctionBeginUser;
  if (E.harvesting) {
    PetscHelpPrintf = E.help_printf;
    PetscVFPrintf   = E.vfprintf;
    E.harvesting    = PETSC_FALSE;
    if (!E.user_help) PetscCall(PetscOptionsClearValue(NULL, "-help"));
  }
  E.input = PETSC_FALSE;
  if (E.deferred) PetscCall(PetscFPrintf(PETSC_COMM_SELF, PETSC_STDOUT, "%s", E.deferred)); /* rank 0 only had them */
  free(E.deferred);
  E.deferred  = NULL;
  E.ndeferred = 0;
  PetscFunctionReturn(0);
}

/* Wait for req; a rank that refused gives up after the timeout (another rank is stuck elsewhere). */
static PetscBool WaitAgreed(MPI_Request *req, PetscBool bounded)
{
  double       limit = 30.0, t0 = MPI_Wtime();
  const char  *env   = getenv("HBSPH_AGREE_TIMEOUT");
  int          done  = 0;
  if (env) limit = atof(env);
  if (!bounded) {
    MPI_Wait(req, MPI_STATUS_IGNORE);
    return PETSC_TRUE;
  }
  while (!done) {
    MPI_Test(req, &done, MPI_STATUS_IGNORE);
    if (!done) {
      if (MPI_Wtime() - t0 > limit) return PETSC_FALSE;
      usleep(1000);
    }
  }
  return PETSC_TRUE;
}

int HbsphEnd(PetscErrorCode ierr, int code)
{
  char        line[1024] = "";
  int         rank, size, mine, agreed = 0;
  PetscBool   refused;
  MPI_Request req;

  if (ierr && !IsRefusal()) {
    /* an internal failure: PETSc's trace (replayed if it was recorded), then PETSc's abort from main */
    if (E.harvesting) {
      PetscHelpPrintf = E.help_printf;
      PetscVFPrintf   = E.vfprintf;
      E.harvesting    = PETSC_FALSE;
    }
    if (E.recording)
      for (int k = 0; k < E.nframes; k++) (void)PetscTraceBackErrorHandler(PETSC_COMM_SELF, E.frames[k].line, E.frames[k].func, E.frames[k].file, E.frames[k].n, E.frames[k].p, E.frames[k].mess, NULL);
    E.recording = PETSC_FALSE;
    (void)PetscPopErrorHandler();
    return (int)PetscError(PETSC_COMM_SELF, __LINE__, "main", __FILE__, ierr, PETSC_ERROR_REPEAT, " ");
  }
  refused = (PetscBool)(ierr != 0);
  MPI_Comm_rank(E.comm, &rank);
  MPI_Comm_size(E.comm, &size);
  if (refused) Compose(line, sizeof(line));
  /* the lowest refusing rank: encoded as size - rank, so that MPI_MAX finds it */
  mine = refused ? size - rank : 0;
  MPI_Iallreduce(&mine, &agreed, 1, MPI_INT, MPI_MAX, E.comm, &req);
  if (!WaitAgreed(&req, refused)) {
    fprintf(stderr, "hbsph: error: %s\n", line);
    fflush(stderr);
    MPI_Abort(MPI_COMM_WORLD, HBSPH_EXIT_REFUSED);
  }
  if (agreed) {
    const int from = size - agreed;
    MPI_Ibcast(line, (int)sizeof(line), MPI_CHAR, from, E.comm, &req);
    if (!WaitAgreed(&req, refused)) MPI_Abort(MPI_COMM_WORLD, HBSPH_EXIT_REFUSED);
    if (!rank) {
      fprintf(stderr, "hbsph: error: %s\n", line);
      fflush(stderr);
    }
    code = HBSPH_EXIT_REFUSED;
    (void)PetscOptionsSetValue(NULL, "-options_left", "false"); /* no list of unused options after a refusal */
  }
  if (agreed) {
    free(E.deferred); /* a refused run prints only its line */
    E.deferred = NULL;
  }
  (void)HbsphErrorsEndInput(); /* PETSc's printing back, and no -help left for PetscFinalize */
  (void)PetscPopErrorHandler();
  MPI_Comm_free(&E.comm);
  (void)PetscFinalize();
  MPI_Finalize();
  HbsphOptionsFilesFree(E.argc, E.argv);
  free(E.known);
  return code;
}
