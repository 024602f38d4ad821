/*
 * A minimal FMI 2.0 co-simulation host in C: it loads each FMU's shared library with
 * dlopen and drives it through fmi2Instantiate and the rest, as Simulink or
 * OpenModelica do. It knows nothing about the models: a plan file says which FMUs,
 * start values, connections, signals and time grid to use. It has no event logic: a
 * timed sequence (arming, take-off, position control) comes from an FMU, the
 * sequencer, whose Integer and Boolean outputs are connected like any signal.
 *
 *     fmi_host [--timing | --profile] [--threads N] [--handoff K] [--delete-after] PLAN OUT.csv [PLAN OUT.csv ...]
 *
 * Plan (one record per line, fields separated by blanks, strings percent-encoded):
 *
 *     quadfmu-c-host-plan 2
 *     step_size H | start_time T0 | stop_time T1 | n_steps N
 *     algorithm jacobi|gauss-seidel
 *     fmu I NAME MODEL_IDENTIFIER GUID UNZIPDIR           (I = 0, 1, ... in order)
 *     param I R|I|B|S VR VALUE                            (start values, in order)
 *     record I R|I|B VR NAME                              (one column of the buffer each)
 *     hold COLUMN SOURCE                                  (column past the records that holds
 *                                                          SOURCE's value of the step's start)
 *     link I R|I|B VR COLUMN                              (input VR of FMU I <- column)
 *     order I ...                                         (Gauss-Seidel stepping order)
 *     init_order I ...                                    (initialization exchange order)
 *
 * Semantics (those of the quadfmu orchestrator): instantiate, setupExperiment, start
 * values, enterInitializationMode; read the outputs of every FMU in init_order; then
 * in init_order set each FMU's connected inputs and read its outputs again;
 * exitInitializationMode, read all outputs: row 0 at t0. Step k (t = t0 + k h):
 * Jacobi: set every FMU's inputs from the buffer, then doStep each FMU and read its
 * outputs; Gauss-Seidel: copy each hold column from its source, then per FMU in `order`, set
 * inputs, doStep, read outputs (a hold column is copied after the first read of the
 * initialization too). The
 * buffer after step k is row k + 1. The buffer holds doubles: an Integer or Boolean
 * signal is stored as its value (exact), set with fmi2SetInteger / fmi2SetBoolean and
 * read with fmi2GetInteger / fmi2GetBoolean.
 *
 * Several PLAN OUT.csv pairs run one after the other in the same process, each system
 * loaded, run, freed and unloaded before the next; with --delete-after the host also
 * deletes each system's FMU folders (UNZIPDIR) before it loads the next, as a host that
 * extracts FMUs into temporary folders does.
 *
 * Threads (FMI 2.0 lets a host call an instance from any thread, one call at a time):
 *   --threads N   runs N copies of each system, each with its own instances, in N threads
 *                 at once; copy k > 0 writes OUT.csv.k;
 *   --handoff K   instantiates and initializes on one thread (per copy), then steps each
 *                 block of K steps on a new thread (the instances move from thread to
 *                 thread), and frees them on the main thread.
 * --timing prints, per system, "fmi_host: N steps in S s" (the stepping loop's wall time);
 * --profile prints it too and, per FMU, "fmi_host: NAME set S doStep S get S": the wall time
 * of the fmi2Set*, fmi2DoStep and fmi2Get* calls of the stepping loop (a clock read around
 * each call, which --timing leaves out).
 *
 * A call returning fmi2Discard, fmi2Error or fmi2Fatal stops the run (exit code 3).
 * After fmi2Fatal nothing else is called on any instance of that FMU, not even
 * fmi2FreeInstance; after fmi2Error only fmi2FreeInstance is.
 *
 * Exit codes: 0 every run complete, 2 bad usage or plan, 3 an FMU call failed, 4 an FMU
 * library could not be loaded. At the end the host frees every instance, unloads every
 * library (dlclose) and returns from main, as an application that unloads its FMUs and
 * exits normally does: library destructors and exit handlers run.
 */
#define _XOPEN_SOURCE 700
#include <ctype.h>
#include <dlfcn.h>
#include <ftw.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

#define MAX_FMUS 64
#define MAX_COPIES 16
#define LINE_MAX_LEN 65536

/* the connected inputs or the recorded outputs of one type of one FMU */
typedef struct {
    int n, cap;
    fmi2ValueReference *vr;
    int *col;
    double *real;
    int *integer;          /* fmi2Integer and fmi2Boolean are both int */
} Ports;

enum { REAL, INTEGER, BOOLEAN, N_TYPES };

typedef struct {
    char *name, *ident, *guid, *unzipdir;
    void *lib;
    fmi2Component c;
    int fatal, errored, initialized;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *freeInstance;
    fmi2SetupExperimentTYPE *setupExperiment;
    fmi2EnterInitializationModeTYPE *enterInitializationMode;
    fmi2ExitInitializationModeTYPE *exitInitializationMode;
    fmi2TerminateTYPE *terminate;
    fmi2SetRealTYPE *setReal;
    fmi2SetIntegerTYPE *setInteger;
    fmi2SetBooleanTYPE *setBoolean;
    fmi2SetStringTYPE *setString;
    fmi2GetRealTYPE *getReal;
    fmi2GetIntegerTYPE *getInteger;
    fmi2GetBooleanTYPE *getBoolean;
    fmi2DoStepTYPE *doStep;
    Ports in[N_TYPES], out[N_TYPES];   /* connected inputs, recorded outputs, per type */
    double set_s, step_s, get_s;       /* --profile: the stepping loop's calls */
} Fmu;

typedef struct {
    int fmu;
    char type;
    fmi2ValueReference vr;
    char *value;
} Setting;

/* one system: the plan, its instances and its record */
typedef struct {
    const char *out;
    Fmu fmus[MAX_FMUS];
    int n_fmus;
    Setting *params;
    int n_params;
    char **col_names;
    int n_cols;
    int *hold_col, *hold_src, n_hold;   /* Gauss-Seidel: buffer columns past the records */
    int order[MAX_FMUS], n_order, init_order[MAX_FMUS], n_init_order;
    double step_size, start_time, stop_time;
    long n_steps;
    int jacobi;
    double *buf, *rec;
    long rows, next_step;
    int failed;            /* 0, or the exit code of the failure */
    double loop_s;
    int profile;           /* in the stepping loop with --profile: the calls are timed */
} System;

static void die(const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    fputs("fmi_host: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    exit(2);
}

static void *xrealloc(void *p, size_t n) {
    void *q = realloc(p, n);
    if (!q) die("out of memory");
    return q;
}

/* percent-decoding of a plan field */
static char *decode(const char *s) {
    size_t n = strlen(s);
    char *out = xrealloc(NULL, n + 1), *o = out;
    for (size_t i = 0; i < n; i++) {
        if (s[i] == '%' && i + 2 < n && isxdigit((unsigned char)s[i + 1]) &&
            isxdigit((unsigned char)s[i + 2])) {
            char hex[3] = {s[i + 1], s[i + 2], 0};
            *o++ = (char)strtol(hex, NULL, 16);
            i += 2;
        } else {
            *o++ = s[i];
        }
    }
    *o = 0;
    return out;
}

/* logger: pythonfmu passes already formatted text as the format string, so the
   message is printed as is, not through printf */
static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    static const char *names[] = {"OK", "Warning", "Discard", "Error", "Fatal", "Pending"};
    (void)env;
    (void)category;
    if (status == fmi2OK) return;
    fprintf(stderr, "[%s] %s: %s\n", (unsigned)status < 6 ? names[status] : "?",
            instance ? instance : "", message ? message : "");
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static void *sym(Fmu *f, const char *name) {
    void *p = dlsym(f->lib, name);
    if (!p) die("%s: %s not found in the library: %s", f->name, name, dlerror());
    return p;
}

static int load(Fmu *f) {
    char path[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", f->unzipdir, f->ident);
    /* other FMUs may already have loaded the same library (same model): dlopen
       returns the same handle, with a reference count */
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) {
        fprintf(stderr, "fmi_host: cannot load %s: %s\n", path, dlerror());
        return 0;
    }
    f->instantiate = (fmi2InstantiateTYPE *)sym(f, "fmi2Instantiate");
    f->freeInstance = (fmi2FreeInstanceTYPE *)sym(f, "fmi2FreeInstance");
    f->setupExperiment = (fmi2SetupExperimentTYPE *)sym(f, "fmi2SetupExperiment");
    f->enterInitializationMode = (fmi2EnterInitializationModeTYPE *)sym(f, "fmi2EnterInitializationMode");
    f->exitInitializationMode = (fmi2ExitInitializationModeTYPE *)sym(f, "fmi2ExitInitializationMode");
    f->terminate = (fmi2TerminateTYPE *)sym(f, "fmi2Terminate");
    f->setReal = (fmi2SetRealTYPE *)sym(f, "fmi2SetReal");
    f->setInteger = (fmi2SetIntegerTYPE *)sym(f, "fmi2SetInteger");
    f->setBoolean = (fmi2SetBooleanTYPE *)sym(f, "fmi2SetBoolean");
    f->setString = (fmi2SetStringTYPE *)sym(f, "fmi2SetString");
    f->getReal = (fmi2GetRealTYPE *)sym(f, "fmi2GetReal");
    f->getInteger = (fmi2GetIntegerTYPE *)sym(f, "fmi2GetInteger");
    f->getBoolean = (fmi2GetBooleanTYPE *)sym(f, "fmi2GetBoolean");
    f->doStep = (fmi2DoStepTYPE *)sym(f, "fmi2DoStep");
    return 1;
}

/* ------------------------------------------------------------------ status */

static void note_status(System *s, Fmu *f, fmi2Status st) {
    if (st == fmi2Fatal) {
        /* all instances of this FMU (the same library) are corrupted */
        for (int i = 0; i < s->n_fmus; i++)
            if (s->fmus[i].lib == f->lib) s->fmus[i].fatal = 1;
    } else if (st == fmi2Error) {
        f->errored = 1;
    }
}

static int ok(System *s, Fmu *f, fmi2Status st, const char *call, double t) {
    if (st == fmi2OK || st == fmi2Warning) return 1;
    note_status(s, f, st);
    fprintf(stderr, "fmi_host: %s: %s at t = %.17g returned status %d\n", f->name, call, t, (int)st);
    s->failed = 3;
    return 0;
}

static fmi2Status set_value(Fmu *f, char type, fmi2ValueReference vr, const char *value) {
    switch (type) {
    case 'R': {
        fmi2Real x = strtod(value, NULL);
        return f->setReal(f->c, &vr, 1, &x);
    }
    case 'I': {
        fmi2Integer x = (fmi2Integer)strtol(value, NULL, 10);
        return f->setInteger(f->c, &vr, 1, &x);
    }
    case 'B': {
        fmi2Boolean x = (strcmp(value, "1") == 0 || strcmp(value, "true") == 0) ? fmi2True : fmi2False;
        return f->setBoolean(f->c, &vr, 1, &x);
    }
    case 'S': {
        fmi2String x = value;
        return f->setString(f->c, &vr, 1, &x);
    }
    }
    die("unknown type %c", type);
    return fmi2Error;
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int set_typed(System *s, Fmu *f, double t) {
    const double *buf = s->buf;
    Ports *p = &f->in[REAL];
    if (p->n) {
        for (int i = 0; i < p->n; i++) p->real[i] = buf[p->col[i]];
        if (!ok(s, f, f->setReal(f->c, p->vr, (size_t)p->n, p->real), "fmi2SetReal", t)) return 0;
    }
    p = &f->in[INTEGER];
    if (p->n) {
        for (int i = 0; i < p->n; i++) p->integer[i] = (int)buf[p->col[i]];
        if (!ok(s, f, f->setInteger(f->c, p->vr, (size_t)p->n, p->integer), "fmi2SetInteger", t)) return 0;
    }
    p = &f->in[BOOLEAN];
    if (p->n) {
        for (int i = 0; i < p->n; i++) p->integer[i] = buf[p->col[i]] != 0.0 ? fmi2True : fmi2False;
        if (!ok(s, f, f->setBoolean(f->c, p->vr, (size_t)p->n, p->integer), "fmi2SetBoolean", t)) return 0;
    }
    return 1;
}

static int set_inputs(System *s, Fmu *f, double t) {
    if (!s->profile) return set_typed(s, f, t);
    double t0 = now();
    int r = set_typed(s, f, t);
    f->set_s += now() - t0;
    return r;
}

static int get_typed(System *s, Fmu *f, double t) {
    double *buf = s->buf;
    Ports *p = &f->out[REAL];
    if (p->n) {
        if (!ok(s, f, f->getReal(f->c, p->vr, (size_t)p->n, p->real), "fmi2GetReal", t)) return 0;
        for (int i = 0; i < p->n; i++) buf[p->col[i]] = p->real[i];
    }
    p = &f->out[INTEGER];
    if (p->n) {
        if (!ok(s, f, f->getInteger(f->c, p->vr, (size_t)p->n, p->integer), "fmi2GetInteger", t)) return 0;
        for (int i = 0; i < p->n; i++) buf[p->col[i]] = (double)p->integer[i];
    }
    p = &f->out[BOOLEAN];
    if (p->n) {
        if (!ok(s, f, f->getBoolean(f->c, p->vr, (size_t)p->n, p->integer), "fmi2GetBoolean", t)) return 0;
        for (int i = 0; i < p->n; i++) buf[p->col[i]] = p->integer[i] ? 1.0 : 0.0;
    }
    return 1;
}

static int read_outputs(System *s, Fmu *f, double t) {
    if (!s->profile) return get_typed(s, f, t);
    double t0 = now();
    int r = get_typed(s, f, t);
    f->get_s += now() - t0;
    return r;
}

static int do_step(System *s, Fmu *f, double t, double h) {
    double t0 = s->profile ? now() : 0.0;
    fmi2Status st = f->doStep(f->c, t, h, fmi2True);
    if (s->profile) f->step_s += now() - t0;
    if (!ok(s, f, st, "fmi2DoStep", t)) return 0;
    return read_outputs(s, f, t + h);
}

/* ------------------------------------------------------------------ plan */

static int type_index(const char *t, int lineno) {
    if (!strcmp(t, "R")) return REAL;
    if (!strcmp(t, "I")) return INTEGER;
    if (!strcmp(t, "B")) return BOOLEAN;
    die("plan line %d: a signal's type must be R, I or B, got %s", lineno, t);
    return -1;
}

static void add_port(Ports *p, fmi2ValueReference vr, int col) {
    if (p->n == p->cap) {
        p->cap = p->cap ? 2 * p->cap : 16;
        p->vr = xrealloc(p->vr, sizeof(fmi2ValueReference) * (size_t)p->cap);
        p->col = xrealloc(p->col, sizeof(int) * (size_t)p->cap);
        p->real = xrealloc(p->real, sizeof(double) * (size_t)p->cap);
        p->integer = xrealloc(p->integer, sizeof(int) * (size_t)p->cap);
    }
    p->vr[p->n] = vr;
    p->col[p->n++] = col;
}

static void read_plan(System *s, const char *file) {
    FILE *fp = fopen(file, "r");
    if (!fp) die("cannot open the plan %s", file);
    char *line = xrealloc(NULL, LINE_MAX_LEN);
    int lineno = 0;
    s->n_steps = -1;
    while (fgets(line, LINE_MAX_LEN, fp)) {
        lineno++;
        char *tok[16];
        int nt = 0;
        for (char *p = strtok(line, " \t\r\n"); p && nt < 16; p = strtok(NULL, " \t\r\n")) tok[nt++] = p;
        if (nt == 0 || tok[0][0] == '#') continue;
        const char *k = tok[0];
        if (!strcmp(k, "quadfmu-c-host-plan")) {
            if (nt < 2 || strcmp(tok[1], "2")) die("plan line %d: unsupported plan version", lineno);
        } else if (!strcmp(k, "step_size") && nt == 2) {
            s->step_size = strtod(tok[1], NULL);
        } else if (!strcmp(k, "start_time") && nt == 2) {
            s->start_time = strtod(tok[1], NULL);
        } else if (!strcmp(k, "stop_time") && nt == 2) {
            s->stop_time = strtod(tok[1], NULL);
        } else if (!strcmp(k, "n_steps") && nt == 2) {
            s->n_steps = strtol(tok[1], NULL, 10);
        } else if (!strcmp(k, "algorithm") && nt == 2) {
            if (!strcmp(tok[1], "jacobi")) s->jacobi = 1;
            else if (!strcmp(tok[1], "gauss-seidel")) s->jacobi = 0;
            else die("plan line %d: unknown algorithm %s", lineno, tok[1]);
        } else if (!strcmp(k, "fmu") && nt == 6) {
            int i = atoi(tok[1]);
            if (i != s->n_fmus || i >= MAX_FMUS) die("plan line %d: FMUs must be numbered 0, 1, ...", lineno);
            Fmu *f = &s->fmus[s->n_fmus++];
            memset(f, 0, sizeof *f);
            f->name = decode(tok[2]);
            f->ident = decode(tok[3]);
            f->guid = decode(tok[4]);
            f->unzipdir = decode(tok[5]);
        } else if (!strcmp(k, "param") && nt == 5) {
            Setting p;
            p.fmu = atoi(tok[1]);
            p.type = tok[2][0];
            p.vr = (fmi2ValueReference)strtoul(tok[3], NULL, 10);
            p.value = decode(tok[4]);
            if (p.fmu < 0 || p.fmu >= s->n_fmus) die("plan line %d: unknown FMU %d", lineno, p.fmu);
            s->params = xrealloc(s->params, sizeof(Setting) * (size_t)(s->n_params + 1));
            s->params[s->n_params++] = p;
        } else if (!strcmp(k, "record") && nt == 5) {
            int i = atoi(tok[1]);
            if (i < 0 || i >= s->n_fmus) die("plan line %d: unknown FMU %d", lineno, i);
            add_port(&s->fmus[i].out[type_index(tok[2], lineno)], (fmi2ValueReference)strtoul(tok[3], NULL, 10),
                     s->n_cols);
            s->col_names = xrealloc(s->col_names, sizeof(char *) * (size_t)(s->n_cols + 1));
            s->col_names[s->n_cols++] = decode(tok[4]);
        } else if (!strcmp(k, "hold") && nt == 3) {
            s->hold_col = xrealloc(s->hold_col, sizeof(int) * (size_t)(s->n_hold + 1));
            s->hold_src = xrealloc(s->hold_src, sizeof(int) * (size_t)(s->n_hold + 1));
            s->hold_col[s->n_hold] = atoi(tok[1]);
            s->hold_src[s->n_hold++] = atoi(tok[2]);
        } else if (!strcmp(k, "link") && nt == 5) {
            int i = atoi(tok[1]);
            if (i < 0 || i >= s->n_fmus) die("plan line %d: unknown FMU %d", lineno, i);
            add_port(&s->fmus[i].in[type_index(tok[2], lineno)], (fmi2ValueReference)strtoul(tok[3], NULL, 10),
                     atoi(tok[4]));
        } else if (!strcmp(k, "order") || !strcmp(k, "init_order")) {
            int *dst = k[0] == 'o' ? s->order : s->init_order;
            int *n = k[0] == 'o' ? &s->n_order : &s->n_init_order;
            for (int j = 1; j < nt; j++) {
                int i = atoi(tok[j]);
                if (i < 0 || i >= s->n_fmus || *n >= MAX_FMUS) die("plan line %d: unknown FMU %d", lineno, i);
                dst[(*n)++] = i;
            }
        } else {
            die("plan line %d: cannot read '%s' with %d fields", lineno, k, nt);
        }
    }
    free(line);
    fclose(fp);
    if (s->n_fmus == 0 || s->step_size <= 0.0 || s->n_steps < 0) die("the plan needs FMUs, step_size and n_steps");
    if (s->n_order != s->n_fmus || s->n_init_order != s->n_fmus)
        die("the plan needs order and init_order of all FMUs");
    for (int i = 0; i < s->n_fmus; i++)
        for (int ty = 0; ty < N_TYPES; ty++)
            for (int j = 0; j < s->fmus[i].in[ty].n; j++)
                if (s->fmus[i].in[ty].col[j] < 0 || s->fmus[i].in[ty].col[j] >= s->n_cols + s->n_hold)
                    die("link to unknown column");
    for (int j = 0; j < s->n_hold; j++)
        if (s->hold_col[j] != s->n_cols + j || s->hold_src[j] < 0 || s->hold_src[j] >= s->n_cols)
            die("hold columns must follow the recorded ones, in order, each of a recorded source");
    s->buf = calloc((size_t)(s->n_cols + s->n_hold ? s->n_cols + s->n_hold : 1), sizeof(double));
    s->rec = malloc(sizeof(double) * (size_t)(s->n_cols ? s->n_cols : 1) * (size_t)(s->n_steps + 1));
    if (!s->buf || !s->rec) die("out of memory");
}

static void free_plan(System *s) {
    for (int i = 0; i < s->n_fmus; i++) {
        Fmu *f = &s->fmus[i];
        free(f->name);
        free(f->ident);
        free(f->guid);
        free(f->unzipdir);
        for (int ty = 0; ty < N_TYPES; ty++) {
            Ports *ports[2] = {&f->in[ty], &f->out[ty]};
            for (int k = 0; k < 2; k++) {
                free(ports[k]->vr);
                free(ports[k]->col);
                free(ports[k]->real);
                free(ports[k]->integer);
            }
        }
    }
    for (int j = 0; j < s->n_params; j++) free(s->params[j].value);
    for (int j = 0; j < s->n_cols; j++) free(s->col_names[j]);
    free(s->params);
    free(s->col_names);
    free(s->hold_col);
    free(s->hold_src);
    free(s->buf);
    free(s->rec);
}

/* ------------------------------------------------------------------ a run in phases */

static int load_all(System *s) {
    for (int i = 0; i < s->n_fmus; i++)
        if (!load(&s->fmus[i])) {
            for (int j = 0; j < i; j++) dlclose(s->fmus[j].lib);
            for (int j = 0; j < s->n_fmus; j++) s->fmus[j].lib = NULL;
            s->failed = 4;
            return 0;
        }
    return 1;
}

/* instantiation, start values and initialization: row 0 */
/* Gauss-Seidel: the values of the step's start of outputs read through hold columns */
static void hold(System *s) {
    for (int j = 0; j < s->n_hold; j++) s->buf[s->hold_col[j]] = s->buf[s->hold_src[j]];
}

static void initialize(System *s) {
    for (int i = 0; i < s->n_fmus && !s->failed; i++) {
        Fmu *f = &s->fmus[i];
        char uri[4200];
        snprintf(uri, sizeof uri, "file://%s/resources", f->unzipdir);
        f->c = f->instantiate(f->name, fmi2CoSimulation, f->guid, uri, &callbacks, fmi2False, fmi2True);
        if (!f->c) {
            fprintf(stderr, "fmi_host: %s: fmi2Instantiate failed\n", f->name);
            s->failed = 3;
        }
    }
    if (s->failed) return;
    Fmu *F = s->fmus;
    double t0 = s->start_time;
    for (int i = 0; i < s->n_fmus; i++)
        if (!ok(s, &F[i], F[i].setupExperiment(F[i].c, fmi2False, 0.0, t0, fmi2True, s->stop_time),
                "fmi2SetupExperiment", t0)) return;
    for (int j = 0; j < s->n_params; j++) {
        Setting *p = &s->params[j];
        if (!ok(s, &F[p->fmu], set_value(&F[p->fmu], p->type, p->vr, p->value), "fmi2Set (start value)", t0))
            return;
    }
    for (int i = 0; i < s->n_fmus; i++)
        if (!ok(s, &F[i], F[i].enterInitializationMode(F[i].c), "fmi2EnterInitializationMode", t0)) return;
    for (int j = 0; j < s->n_fmus; j++)
        if (!read_outputs(s, &F[s->init_order[j]], t0)) return;
    hold(s);
    for (int j = 0; j < s->n_fmus; j++) {
        Fmu *f = &F[s->init_order[j]];
        if (!set_inputs(s, f, t0) || !read_outputs(s, f, t0)) return;
    }
    for (int i = 0; i < s->n_fmus; i++) {
        if (!ok(s, &F[i], F[i].exitInitializationMode(F[i].c), "fmi2ExitInitializationMode", t0)) return;
        F[i].initialized = 1;
    }
    for (int i = 0; i < s->n_fmus; i++)
        if (!read_outputs(s, &F[i], t0)) return;
    memcpy(s->rec, s->buf, sizeof(double) * (size_t)s->n_cols);
    s->rows = 1;
}

static int profiling = 0;


/* steps up to (not including) `until` */
static void step_until(System *s, long until) {
    s->profile = profiling;
    double t_begin = now();
    if (until > s->n_steps) until = s->n_steps;
    for (long k = s->next_step; k < until && !s->failed; k++) {
        double t = s->start_time + (double)k * s->step_size;
        if (s->jacobi) {
            for (int i = 0; i < s->n_fmus; i++)
                if (!set_inputs(s, &s->fmus[i], t)) return;
            for (int i = 0; i < s->n_fmus; i++)
                if (!do_step(s, &s->fmus[i], t, s->step_size)) return;
        } else {
            hold(s);
            for (int j = 0; j < s->n_fmus; j++) {
                Fmu *f = &s->fmus[s->order[j]];
                if (!set_inputs(s, f, t) || !do_step(s, f, t, s->step_size)) return;
            }
        }
        memcpy(s->rec + (size_t)s->rows * (size_t)s->n_cols, s->buf, sizeof(double) * (size_t)s->n_cols);
        s->rows++;
        s->next_step = k + 1;
    }
    s->loop_s += now() - t_begin;
    s->profile = 0;
}

static void teardown(System *s) {
    for (int i = 0; i < s->n_fmus; i++) {
        Fmu *f = &s->fmus[i];
        if (f->c && f->initialized && !f->fatal && !f->errored) f->terminate(f->c);
    }
    for (int i = 0; i < s->n_fmus; i++) {
        Fmu *f = &s->fmus[i];
        if (f->c && !f->fatal) f->freeInstance(f->c);   /* never after fmi2Fatal */
        f->c = NULL;
    }
}

static void write_record(System *s, const char *file) {
    FILE *out = fopen(file, "w");
    if (!out) die("cannot write %s", file);
    fputs("time", out);
    for (int j = 0; j < s->n_cols; j++) fprintf(out, ",%s", s->col_names[j]);
    fputc('\n', out);
    for (long r = 0; r < s->rows; r++) {
        fprintf(out, "%.17g", s->start_time + (double)r * s->step_size);
        for (int j = 0; j < s->n_cols; j++) fprintf(out, ",%.17g", s->rec[(size_t)r * (size_t)s->n_cols + (size_t)j]);
        fputc('\n', out);
    }
    fclose(out);
}

static void unload(System *s) {
    for (int i = 0; i < s->n_fmus; i++)     /* a library with a fatal instance is left alone */
        if (s->fmus[i].lib && !s->fmus[i].fatal) dlclose(s->fmus[i].lib);
}

static int remove_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw) {
    (void)st;
    (void)flag;
    (void)ftw;
    return remove(path) == 0 ? 0 : -1;
}

static void delete_folders(System *s) {
    for (int i = 0; i < s->n_fmus; i++)
        if (nftw(s->fmus[i].unzipdir, remove_entry, 16, FTW_DEPTH | FTW_PHYS) != 0 && s->fmus[i].unzipdir[0])
            fprintf(stderr, "fmi_host: could not delete %s\n", s->fmus[i].unzipdir);
}

/* ------------------------------------------------------------------ threads */

typedef struct {
    System *s;
    int phase;             /* 0 initialize, 1 step to `until`, 2 the whole run */
    long until;
} Job;

static void *run_job(void *arg) {
    Job *j = (Job *)arg;
    if (j->phase == 0 || j->phase == 2) initialize(j->s);
    if (j->phase == 1 || (j->phase == 2 && !j->s->failed)) step_until(j->s, j->until);
    if (j->phase == 2) teardown(j->s);
    return NULL;
}

/* one job per copy, each on a new thread, all at once */
static void run_jobs(System *systems, int copies, int phase, long until) {
    pthread_t th[MAX_COPIES];
    Job jobs[MAX_COPIES];
    for (int k = 0; k < copies; k++) {
        jobs[k] = (Job){&systems[k], phase, until};
        if (pthread_create(&th[k], NULL, run_job, &jobs[k]) != 0) die("cannot start a thread");
    }
    for (int k = 0; k < copies; k++) pthread_join(th[k], NULL);
}

/* ------------------------------------------------------------------ main */

static int run_plan(const char *plan, const char *out, int copies, long handoff, int timing, int delete_after) {
    static System systems[MAX_COPIES];
    for (int k = 0; k < copies; k++) {
        memset(&systems[k], 0, sizeof systems[k]);
        read_plan(&systems[k], plan);
    }
    int code = 0;
    for (int k = 0; k < copies && !code; k++)
        if (!load_all(&systems[k])) code = 4;
    if (!code) {
        if (handoff > 0) {
            run_jobs(systems, copies, 0, 0);
            for (long at = handoff;; at += handoff) {
                int going = 0;
                for (int k = 0; k < copies; k++) going |= !systems[k].failed && systems[k].next_step < systems[k].n_steps;
                if (!going) break;
                run_jobs(systems, copies, 1, at);
            }
            for (int k = 0; k < copies; k++) teardown(&systems[k]);
        } else if (copies > 1) {
            run_jobs(systems, copies, 2, systems[0].n_steps);
        } else {
            Job j = {&systems[0], 2, systems[0].n_steps};
            run_job(&j);
        }
        for (int k = 0; k < copies; k++) {
            System *s = &systems[k];
            char file[4200];
            if (k == 0) snprintf(file, sizeof file, "%s", out);
            else snprintf(file, sizeof file, "%s.%d", out, k);
            write_record(s, file);
            if (timing) printf("fmi_host: %ld steps in %.6f s\n", s->next_step, s->loop_s);
            for (int i = 0; profiling && i < s->n_fmus; i++)
                printf("fmi_host: %s set %.6f doStep %.6f get %.6f\n", s->fmus[i].name, s->fmus[i].set_s,
                       s->fmus[i].step_s, s->fmus[i].get_s);
            if (s->failed && !code) code = s->failed;
        }
        for (int k = 0; k < copies; k++) unload(&systems[k]);
    }
    if (delete_after) delete_folders(&systems[0]);
    for (int k = 0; k < copies; k++) free_plan(&systems[k]);
    return code;
}

int main(int argc, char **argv) {
    int copies = 1, timing = 0, delete_after = 0, a = 1;
    long handoff = 0;
    for (; a < argc && !strncmp(argv[a], "--", 2); a++) {
        if (!strcmp(argv[a], "--timing")) timing = 1;
        else if (!strcmp(argv[a], "--profile")) timing = profiling = 1;
        else if (!strcmp(argv[a], "--delete-after")) delete_after = 1;
        else if (!strcmp(argv[a], "--threads") && a + 1 < argc) copies = atoi(argv[++a]);
        else if (!strcmp(argv[a], "--handoff") && a + 1 < argc) handoff = atol(argv[++a]);
        else die("unknown option %s", argv[a]);
    }
    if (argc - a < 2 || (argc - a) % 2 || copies < 1 || copies > MAX_COPIES || handoff < 0) {
        fprintf(stderr, "usage: fmi_host [--timing | --profile] [--threads N (1..%d)] [--handoff K] [--delete-after] "
                        "PLAN OUT.csv [PLAN OUT.csv ...]\n", MAX_COPIES);
        return 2;
    }
    int code = 0;
    for (; a + 1 < argc && !code; a += 2) code = run_plan(argv[a], argv[a + 1], copies, handoff, timing, delete_after);
    return code;
}
