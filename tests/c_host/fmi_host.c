/*
 * A minimal FMI 2.0 co-simulation host in C: it loads each FMU's shared library with
 * dlopen and drives it through fmi2Instantiate and the rest, as Simulink or
 * OpenModelica do. It knows nothing about the models: a plan file says which FMUs,
 * start values, connections, signals and time grid to use. It has no event logic: a
 * timed sequence (arming, take-off, position control) comes from an FMU, the
 * sequencer, whose Integer and Boolean outputs are connected like any signal.
 *
 *     fmi_host PLAN OUT.csv
 *
 * Plan (one record per line, fields separated by blanks, strings percent-encoded):
 *
 *     quadfmu-c-host-plan 2
 *     step_size H | start_time T0 | stop_time T1 | n_steps N
 *     algorithm jacobi|gauss-seidel
 *     fmu I NAME MODEL_IDENTIFIER GUID UNZIPDIR           (I = 0, 1, ... in order)
 *     param I R|I|B|S VR VALUE                            (start values, in order)
 *     record I R|I|B VR NAME                              (one column of the buffer each)
 *     link I R|I|B VR COLUMN                              (input VR of FMU I <- column)
 *     order I ...                                         (Gauss-Seidel stepping order)
 *     init_order I ...                                    (initialization exchange order)
 *
 * Semantics (those of the quadfmu orchestrator): instantiate, setupExperiment, start
 * values, enterInitializationMode; read the outputs of every FMU in init_order; then
 * in init_order set each FMU's connected inputs and read its outputs again;
 * exitInitializationMode, read all outputs: row 0 at t0. Step k (t = t0 + k h):
 * Jacobi: set every FMU's inputs from the buffer, then doStep each FMU and read its
 * outputs; Gauss-Seidel: per FMU in `order`, set inputs, doStep, read outputs. The
 * buffer after step k is row k + 1. The buffer holds doubles: an Integer or Boolean
 * signal is stored as its value (exact), set with fmi2SetInteger / fmi2SetBoolean and
 * read with fmi2GetInteger / fmi2GetBoolean.
 *
 * A call returning fmi2Discard, fmi2Error or fmi2Fatal stops the run (exit code 3).
 * After fmi2Fatal nothing else is called on any instance of that FMU, not even
 * fmi2FreeInstance; after fmi2Error only fmi2FreeInstance is.
 *
 * Exit codes: 0 a complete run, 2 bad usage or plan, 3 an FMU call failed, 4 an FMU
 * library could not be loaded. At the end the host frees every instance, unloads every
 * library (dlclose) and returns from main, as an application that unloads its FMUs and
 * exits normally does: library destructors and exit handlers run.
 */
#define _POSIX_C_SOURCE 200809L
#include <ctype.h>
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MAX_FMUS 64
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
} Fmu;

typedef struct {
    int fmu;
    char type;
    fmi2ValueReference vr;
    char *value;
} Setting;

static Fmu fmus[MAX_FMUS];
static int n_fmus = 0;
static Setting *params = NULL;
static int n_params = 0;
static char **col_names = NULL;
static int n_cols = 0;
static int order[MAX_FMUS], n_order = 0, init_order[MAX_FMUS], n_init_order = 0;
static double step_size = 0.0, start_time = 0.0, stop_time = 0.0;
static long n_steps = -1;
static int jacobi = 0;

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

static int failed = 0;

static void note_status(Fmu *f, fmi2Status s) {
    if (s == fmi2Fatal) {
        /* all instances of this FMU (the same library) are corrupted */
        for (int i = 0; i < n_fmus; i++)
            if (fmus[i].lib == f->lib) fmus[i].fatal = 1;
    } else if (s == fmi2Error) {
        f->errored = 1;
    }
}

static int ok(Fmu *f, fmi2Status s, const char *call, double t) {
    if (s == fmi2OK || s == fmi2Warning) return 1;
    note_status(f, s);
    fprintf(stderr, "fmi_host: %s: %s at t = %.17g returned status %d\n", f->name, call, t, (int)s);
    failed = 1;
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

static int set_inputs(Fmu *f, const double *buf, double t) {
    Ports *p = &f->in[REAL];
    if (p->n) {
        for (int i = 0; i < p->n; i++) p->real[i] = buf[p->col[i]];
        if (!ok(f, f->setReal(f->c, p->vr, (size_t)p->n, p->real), "fmi2SetReal", t)) return 0;
    }
    p = &f->in[INTEGER];
    if (p->n) {
        for (int i = 0; i < p->n; i++) p->integer[i] = (int)buf[p->col[i]];
        if (!ok(f, f->setInteger(f->c, p->vr, (size_t)p->n, p->integer), "fmi2SetInteger", t)) return 0;
    }
    p = &f->in[BOOLEAN];
    if (p->n) {
        for (int i = 0; i < p->n; i++) p->integer[i] = buf[p->col[i]] != 0.0 ? fmi2True : fmi2False;
        if (!ok(f, f->setBoolean(f->c, p->vr, (size_t)p->n, p->integer), "fmi2SetBoolean", t)) return 0;
    }
    return 1;
}

static int read_outputs(Fmu *f, double *buf, double t) {
    Ports *p = &f->out[REAL];
    if (p->n) {
        if (!ok(f, f->getReal(f->c, p->vr, (size_t)p->n, p->real), "fmi2GetReal", t)) return 0;
        for (int i = 0; i < p->n; i++) buf[p->col[i]] = p->real[i];
    }
    p = &f->out[INTEGER];
    if (p->n) {
        if (!ok(f, f->getInteger(f->c, p->vr, (size_t)p->n, p->integer), "fmi2GetInteger", t)) return 0;
        for (int i = 0; i < p->n; i++) buf[p->col[i]] = (double)p->integer[i];
    }
    p = &f->out[BOOLEAN];
    if (p->n) {
        if (!ok(f, f->getBoolean(f->c, p->vr, (size_t)p->n, p->integer), "fmi2GetBoolean", t)) return 0;
        for (int i = 0; i < p->n; i++) buf[p->col[i]] = p->integer[i] ? 1.0 : 0.0;
    }
    return 1;
}

static int do_step(Fmu *f, double *buf, double t, double h) {
    if (!ok(f, f->doStep(f->c, t, h, fmi2True), "fmi2DoStep", t)) return 0;
    return read_outputs(f, buf, t + h);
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

static void read_plan(const char *file) {
    FILE *fp = fopen(file, "r");
    if (!fp) die("cannot open the plan %s", file);
    char *line = xrealloc(NULL, LINE_MAX_LEN);
    int lineno = 0;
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
            step_size = strtod(tok[1], NULL);
        } else if (!strcmp(k, "start_time") && nt == 2) {
            start_time = strtod(tok[1], NULL);
        } else if (!strcmp(k, "stop_time") && nt == 2) {
            stop_time = strtod(tok[1], NULL);
        } else if (!strcmp(k, "n_steps") && nt == 2) {
            n_steps = strtol(tok[1], NULL, 10);
        } else if (!strcmp(k, "algorithm") && nt == 2) {
            if (!strcmp(tok[1], "jacobi")) jacobi = 1;
            else if (!strcmp(tok[1], "gauss-seidel")) jacobi = 0;
            else die("plan line %d: unknown algorithm %s", lineno, tok[1]);
        } else if (!strcmp(k, "fmu") && nt == 6) {
            int i = atoi(tok[1]);
            if (i != n_fmus || i >= MAX_FMUS) die("plan line %d: FMUs must be numbered 0, 1, ...", lineno);
            Fmu *f = &fmus[n_fmus++];
            memset(f, 0, sizeof *f);
            f->name = decode(tok[2]);
            f->ident = decode(tok[3]);
            f->guid = decode(tok[4]);
            f->unzipdir = decode(tok[5]);
        } else if (!strcmp(k, "param") && nt == 5) {
            Setting s;
            s.fmu = atoi(tok[1]);
            s.type = tok[2][0];
            s.vr = (fmi2ValueReference)strtoul(tok[3], NULL, 10);
            s.value = decode(tok[4]);
            if (s.fmu < 0 || s.fmu >= n_fmus) die("plan line %d: unknown FMU %d", lineno, s.fmu);
            params = xrealloc(params, sizeof(Setting) * (size_t)(n_params + 1));
            params[n_params++] = s;
        } else if (!strcmp(k, "record") && nt == 5) {
            int i = atoi(tok[1]);
            if (i < 0 || i >= n_fmus) die("plan line %d: unknown FMU %d", lineno, i);
            add_port(&fmus[i].out[type_index(tok[2], lineno)], (fmi2ValueReference)strtoul(tok[3], NULL, 10),
                     n_cols);
            col_names = xrealloc(col_names, sizeof(char *) * (size_t)(n_cols + 1));
            col_names[n_cols++] = decode(tok[4]);
        } else if (!strcmp(k, "link") && nt == 5) {
            int i = atoi(tok[1]);
            if (i < 0 || i >= n_fmus) die("plan line %d: unknown FMU %d", lineno, i);
            add_port(&fmus[i].in[type_index(tok[2], lineno)], (fmi2ValueReference)strtoul(tok[3], NULL, 10),
                     atoi(tok[4]));
        } else if (!strcmp(k, "order") || !strcmp(k, "init_order")) {
            int *dst = k[0] == 'o' ? order : init_order;
            int *n = k[0] == 'o' ? &n_order : &n_init_order;
            for (int j = 1; j < nt; j++) {
                int i = atoi(tok[j]);
                if (i < 0 || i >= n_fmus) die("plan line %d: unknown FMU %d", lineno, i);
                dst[(*n)++] = i;
            }
        } else {
            die("plan line %d: cannot read '%s' with %d fields", lineno, k, nt);
        }
    }
    free(line);
    fclose(fp);
    if (n_fmus == 0 || step_size <= 0.0 || n_steps < 0) die("the plan needs FMUs, step_size and n_steps");
    if (n_order != n_fmus || n_init_order != n_fmus) die("the plan needs order and init_order of all FMUs");
    for (int i = 0; i < n_fmus; i++)
        for (int ty = 0; ty < N_TYPES; ty++)
            for (int j = 0; j < fmus[i].in[ty].n; j++)
                if (fmus[i].in[ty].col[j] < 0 || fmus[i].in[ty].col[j] >= n_cols) die("link to unknown column");
}

/* ------------------------------------------------------------------ main */

int main(int argc, char **argv) {
    if (argc != 3) {
        fprintf(stderr, "usage: fmi_host PLAN OUT.csv\n");
        return 2;
    }
    read_plan(argv[1]);
    double *buf = calloc((size_t)(n_cols ? n_cols : 1), sizeof(double));
    double *rec = malloc(sizeof(double) * (size_t)(n_cols ? n_cols : 1) * (size_t)(n_steps + 1));
    if (!buf || !rec) die("out of memory");
    long rows = 0;

    for (int i = 0; i < n_fmus; i++)
        if (!load(&fmus[i])) {
            for (int j = 0; j < i; j++) dlclose(fmus[j].lib);
            return 4;
        }
    for (int i = 0; i < n_fmus && !failed; i++) {
        Fmu *f = &fmus[i];
        char uri[4200];
        snprintf(uri, sizeof uri, "file://%s/resources", f->unzipdir);
        f->c = f->instantiate(f->name, fmi2CoSimulation, f->guid, uri, &callbacks, fmi2False, fmi2True);
        if (!f->c) {
            fprintf(stderr, "fmi_host: %s: fmi2Instantiate failed\n", f->name);
            failed = 1;
        }
    }
    if (failed) goto teardown;
    for (int i = 0; i < n_fmus; i++)
        if (!ok(&fmus[i], fmus[i].setupExperiment(fmus[i].c, fmi2False, 0.0, start_time, fmi2True, stop_time),
                "fmi2SetupExperiment", start_time)) goto teardown;
    for (int j = 0; j < n_params; j++) {
        Setting *s = &params[j];
        if (!ok(&fmus[s->fmu], set_value(&fmus[s->fmu], s->type, s->vr, s->value), "fmi2Set (start value)",
                start_time)) goto teardown;
    }
    for (int i = 0; i < n_fmus; i++)
        if (!ok(&fmus[i], fmus[i].enterInitializationMode(fmus[i].c), "fmi2EnterInitializationMode",
                start_time)) goto teardown;
    for (int j = 0; j < n_fmus; j++)
        if (!read_outputs(&fmus[init_order[j]], buf, start_time)) goto teardown;
    for (int j = 0; j < n_fmus; j++) {
        Fmu *f = &fmus[init_order[j]];
        if (!set_inputs(f, buf, start_time) || !read_outputs(f, buf, start_time)) goto teardown;
    }
    for (int i = 0; i < n_fmus; i++) {
        if (!ok(&fmus[i], fmus[i].exitInitializationMode(fmus[i].c), "fmi2ExitInitializationMode", start_time))
            goto teardown;
        fmus[i].initialized = 1;
    }
    for (int i = 0; i < n_fmus; i++)
        if (!read_outputs(&fmus[i], buf, start_time)) goto teardown;
    memcpy(rec, buf, sizeof(double) * (size_t)n_cols);
    rows = 1;

    for (long k = 0; k < n_steps; k++) {
        double t = start_time + (double)k * step_size;
        if (jacobi) {
            for (int i = 0; i < n_fmus; i++)
                if (!set_inputs(&fmus[i], buf, t)) goto teardown;
            for (int i = 0; i < n_fmus; i++)
                if (!do_step(&fmus[i], buf, t, step_size)) goto teardown;
        } else {
            for (int j = 0; j < n_fmus; j++) {
                Fmu *f = &fmus[order[j]];
                if (!set_inputs(f, buf, t) || !do_step(f, buf, t, step_size)) goto teardown;
            }
        }
        memcpy(rec + (size_t)rows * (size_t)n_cols, buf, sizeof(double) * (size_t)n_cols);
        rows++;
    }

teardown:
    for (int i = 0; i < n_fmus; i++) {
        Fmu *f = &fmus[i];
        if (f->c && f->initialized && !f->fatal && !f->errored) f->terminate(f->c);
    }
    for (int i = 0; i < n_fmus; i++) {
        Fmu *f = &fmus[i];
        if (f->c && !f->fatal) f->freeInstance(f->c);   /* never after fmi2Fatal */
        f->c = NULL;
    }
    FILE *out = fopen(argv[2], "w");
    if (!out) die("cannot write %s", argv[2]);
    fputs("time", out);
    for (int j = 0; j < n_cols; j++) fprintf(out, ",%s", col_names[j]);
    fputc('\n', out);
    for (long r = 0; r < rows; r++) {
        fprintf(out, "%.17g", start_time + (double)r * step_size);
        for (int j = 0; j < n_cols; j++) fprintf(out, ",%.17g", rec[(size_t)r * (size_t)n_cols + (size_t)j]);
        fputc('\n', out);
    }
    fclose(out);
    for (int i = 0; i < n_fmus; i++)     /* a library with a fatal instance is left alone */
        if (fmus[i].lib && !fmus[i].fatal) dlclose(fmus[i].lib);
    free(buf);
    free(rec);
    return failed ? 3 : 0;
}
