/* The FMI 2.0 co-simulation interface of a native counterpart FMU: one translation unit per FMU.
 *
 * A model's C file defines, before it includes this file:
 *   MODEL_IDENTIFIER, MODEL_GUID            strings, as in its modelDescription.xml
 *   N_REAL, N_BOOLEAN                       the number of Real and Boolean variables; their value
 *                                           references are 0 .. N - 1 of each type
 *   ModelState                              a struct of plain values (no pointers): the model's
 *                                           internal state, saved with the FMU state
 *   FEEDTHROUGH                             1: outputs follow the inputs at the same instant (a
 *                                           controller, computed on demand); 0: outputs are the
 *                                           state after the last doStep (a plant)
 * and the tables and functions
 *   static const double REAL_START[N_REAL]; static const int REAL_KIND[N_REAL];
 *   static const int BOOLEAN_START[N_BOOLEAN]; static const int BOOLEAN_KIND[N_BOOLEAN];
 *       (KIND: K_PARAMETER, K_INPUT or K_OUTPUT)
 *   static int model_initialize(Data *d, char *msg, size_t n);   parameters -> state, outputs
 *   static int model_outputs(Data *d, char *msg, size_t n);      outputs for the present inputs
 *   static int model_step(Data *d, double t, double h, char *msg, size_t n);
 * Each returns 0 on success, else writes a one-line message; model_initialize's message
 * names the invalid parameter.
 *
 * The calling sequence of FMI 2.0 (section 4.2.4) is enforced; every refused call logs why.
 */
#ifndef FMI2_COSIM_H
#define FMI2_COSIM_H

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

enum { K_PARAMETER = 0, K_INPUT = 1, K_OUTPUT = 2 };
enum { P_INSTANTIATED, P_INITIALIZATION, P_STEP, P_TERMINATED, P_ERROR };

#define NB_ (N_BOOLEAN > 0 ? N_BOOLEAN : 1)

typedef struct {
    double r[N_REAL];
    int b[NB_];
    ModelState s;
    double time;
    int phase;
    int stale;            /* an input changed since the outputs were computed */
    int fresh;            /* the outputs were computed from the present state (a step clears it) */
    int failed;           /* initialization or a step failed: every later step is refused */
} Data;

typedef struct {
    Data d;
    fmi2CallbackFunctions cb;
    char name[256];
    int logging;
} Instance;

#define SERIAL_MAGIC 0x51464d55u   /* 'QFMU' */

/* the model's tables and functions, defined in its C file after this header */
static const double REAL_START[N_REAL];
static const int REAL_KIND[N_REAL];
static const int BOOLEAN_START[NB_];
static const int BOOLEAN_KIND[NB_];
static int model_initialize(Data *d, char *msg, size_t n);
static int model_outputs(Data *d, char *msg, size_t n);
static int model_step(Data *d, double t, double h, char *msg, size_t n);

/* The message goes to the host formatted, as the logger's format string with every '%' doubled:
 * a C host that formats it prints it as it is, and a host that reads the string as the message
 * (most Python hosts) gets the text. */
static void say(Instance *c, fmi2Status status, const char *category, const char *fmt, ...) {
    char buf[1024], out[2048];
    size_t i, k = 0;
    va_list ap;
    if (c == NULL || c->cb.logger == NULL) return;
    if (!c->logging && status == fmi2OK) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    for (i = 0; buf[i] != '\0' && k + 2 < sizeof out; i++) {
        out[k++] = buf[i];
        if (buf[i] == '%') out[k++] = '%';
    }
    out[k] = '\0';
    c->cb.logger(c->cb.componentEnvironment, c->name, status, category, out);
}

static void reset_values(Data *d) {
    int i;
    memset(d, 0, sizeof *d);
    for (i = 0; i < N_REAL; i++) d->r[i] = REAL_START[i];
    for (i = 0; i < N_BOOLEAN; i++) d->b[i] = BOOLEAN_START[i];
    d->phase = P_INSTANTIATED;
    d->stale = 1;
}

/* outputs for the present inputs (feedthrough models): computed when an input changed since, or
 * (for a step) when they were computed before the state the step starts from. Between a step and
 * the next set, the outputs hold the command of the step. */
static fmi2Status refresh(Instance *c, int stepping) {
    char msg[512] = "";
    if (!FEEDTHROUGH || c->d.failed || !(c->d.stale || (stepping && !c->d.fresh))) return fmi2OK;
    if (model_outputs(&c->d, msg, sizeof msg) != 0) {
        say(c, fmi2Error, "logStatusError", "%s", msg);
        return fmi2Error;
    }
    c->d.stale = 0;
    c->d.fresh = 1;
    return fmi2OK;
}

/* ---------------------------------------------------------------- inquiry, instantiation */

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n,
                                           const fmi2String categories[]) {
    Instance *c = (Instance *)comp;
    (void)n; (void)categories;
    if (c == NULL) return fmi2Error;
    c->logging = on ? 1 : 0;
    return fmi2OK;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                                          fmi2String location, const fmi2CallbackFunctions *cb,
                                          fmi2Boolean visible, fmi2Boolean logging) {
    Instance *c;
    (void)location; (void)visible;
    if (cb == NULL || cb->logger == NULL) return NULL;
    if (type != fmi2CoSimulation) {
        cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                   "%s: this FMU supports co-simulation only", MODEL_IDENTIFIER);
        return NULL;
    }
    if (guid == NULL || strcmp(guid, MODEL_GUID) != 0) {
        cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                   "%s: GUID %s does not match this binary's %s", MODEL_IDENTIFIER,
                   guid ? guid : "(null)", MODEL_GUID);
        return NULL;
    }
    c = (Instance *)calloc(1, sizeof *c);
    if (c == NULL) return NULL;
    c->cb = *cb;
    snprintf(c->name, sizeof c->name, "%s", name ? name : MODEL_IDENTIFIER);
    c->logging = logging ? 1 : 0;
    reset_values(&c->d);
    return c;
}

FMI2_Export void fmi2FreeInstance(fmi2Component comp) { free(comp); }

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tolDefined, fmi2Real tol,
                                           fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop) {
    Instance *c = (Instance *)comp;
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    if (c == NULL) return fmi2Error;
    if (c->d.phase != P_INSTANTIATED) {
        say(c, fmi2Error, "logStatusError", "fmi2SetupExperiment: only after fmi2Instantiate");
        return fmi2Error;
    }
    c->d.time = start;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (c == NULL) return fmi2Error;
    if (c->d.phase != P_INSTANTIATED) {
        say(c, fmi2Error, "logStatusError", "fmi2EnterInitializationMode: only after fmi2Instantiate");
        return fmi2Error;
    }
    c->d.phase = P_INITIALIZATION;
    c->d.stale = 1;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    char msg[512] = "";
    if (c == NULL) return fmi2Error;
    if (c->d.phase != P_INITIALIZATION) {
        say(c, fmi2Error, "logStatusError", "fmi2ExitInitializationMode: not in initialization mode");
        return fmi2Error;
    }
    c->d.phase = P_STEP;
    if (model_initialize(&c->d, msg, sizeof msg) != 0) {
        c->d.failed = 1;
        say(c, fmi2Error, "logStatusError", "%s: %s", c->name, msg);
        return fmi2Error;
    }
    c->d.stale = 1;
    return refresh(c, 0);
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (c == NULL) return fmi2Error;
    c->d.phase = P_TERMINATED;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (c == NULL) return fmi2Error;
    reset_values(&c->d);
    return fmi2OK;
}

/* ---------------------------------------------------------------- values */

static int check_refs(Instance *c, const fmi2ValueReference vr[], size_t n, int count, const char *what) {
    size_t i;
    if (n > 0 && vr == NULL) return 0;
    for (i = 0; i < n; i++) {
        if (vr[i] >= (fmi2ValueReference)count) {
            say(c, fmi2Error, "logStatusError", "%s: value reference %u is not a variable of this FMU",
                what, (unsigned)vr[i]);
            return 0;
        }
    }
    return 1;
}

static int may_set(Instance *c, int kind, const char *what, fmi2ValueReference vr) {
    if (kind == K_OUTPUT) {
        say(c, fmi2Error, "logStatusError", "%s: value reference %u is an output", what, (unsigned)vr);
        return 0;
    }
    if (kind == K_PARAMETER && c->d.phase != P_INSTANTIATED && c->d.phase != P_INITIALIZATION) {
        say(c, fmi2Error, "logStatusError", "%s: value reference %u is a fixed parameter, set only "
            "before initialization ends", what, (unsigned)vr);
        return 0;
    }
    return 1;
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Instance *c = (Instance *)comp;
    size_t i;
    if (c == NULL || !check_refs(c, vr, n, N_REAL, "fmi2GetReal")) return fmi2Error;
    if (n > 0 && value == NULL) return fmi2Error;
    if (c->d.phase == P_INITIALIZATION || c->d.phase == P_STEP) {
        /* in initialization mode the outputs follow the parameters and inputs set so far */
        if (c->d.phase == P_INITIALIZATION && FEEDTHROUGH) {
            Data probe = c->d;
            char msg[512] = "";
            if (model_initialize(&probe, msg, sizeof msg) == 0 && model_outputs(&probe, msg, sizeof msg) == 0)
                for (i = 0; i < N_REAL; i++) if (REAL_KIND[i] == K_OUTPUT) c->d.r[i] = probe.r[i];
        } else if (c->d.phase == P_INITIALIZATION) {
            Data probe = c->d;
            char msg[512] = "";
            if (model_initialize(&probe, msg, sizeof msg) == 0)
                for (i = 0; i < N_REAL; i++) if (REAL_KIND[i] == K_OUTPUT) c->d.r[i] = probe.r[i];
        } else if (refresh(c, 0) != fmi2OK) {
            return fmi2Error;
        }
    }
    for (i = 0; i < n; i++) value[i] = c->d.r[vr[i]];
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    Instance *c = (Instance *)comp;
    (void)value;
    if (c == NULL) return fmi2Error;
    if (n > 0) {
        say(c, fmi2Error, "logStatusError", "fmi2GetInteger: this FMU has no Integer variables (vr %u)",
            vr ? (unsigned)vr[0] : 0u);
        return fmi2Error;
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    Instance *c = (Instance *)comp;
    size_t i;
    if (c == NULL || !check_refs(c, vr, n, N_BOOLEAN, "fmi2GetBoolean")) return fmi2Error;
    if (n > 0 && value == NULL) return fmi2Error;
    for (i = 0; i < n; i++) value[i] = c->d.b[vr[i]] ? fmi2True : fmi2False;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    Instance *c = (Instance *)comp;
    (void)value;
    if (c == NULL) return fmi2Error;
    if (n > 0) {
        say(c, fmi2Error, "logStatusError", "fmi2GetString: this FMU has no String variables (vr %u)",
            vr ? (unsigned)vr[0] : 0u);
        return fmi2Error;
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Instance *c = (Instance *)comp;
    size_t i;
    if (c == NULL || !check_refs(c, vr, n, N_REAL, "fmi2SetReal")) return fmi2Error;
    if (n > 0 && value == NULL) return fmi2Error;
    for (i = 0; i < n; i++)
        if (!may_set(c, REAL_KIND[vr[i]], "fmi2SetReal", vr[i])) return fmi2Error;
    for (i = 0; i < n; i++) c->d.r[vr[i]] = value[i];
    if (n > 0) c->d.stale = 1;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
    (void)value;
    return fmi2GetInteger(comp, vr, n, NULL);
}

FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    Instance *c = (Instance *)comp;
    size_t i;
    if (c == NULL || !check_refs(c, vr, n, N_BOOLEAN, "fmi2SetBoolean")) return fmi2Error;
    if (n > 0 && value == NULL) return fmi2Error;
    for (i = 0; i < n; i++)
        if (!may_set(c, BOOLEAN_KIND[vr[i]], "fmi2SetBoolean", vr[i])) return fmi2Error;
    for (i = 0; i < n; i++) c->d.b[vr[i]] = value[i] ? 1 : 0;
    if (n > 0) c->d.stale = 1;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    (void)value;
    return fmi2GetString(comp, vr, n, NULL);
}

/* ---------------------------------------------------------------- FMU state */

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    Instance *c = (Instance *)comp;
    Data *copy;
    if (c == NULL || state == NULL) return fmi2Error;
    copy = (Data *)(*state != NULL ? *state : malloc(sizeof(Data)));
    if (copy == NULL) return fmi2Error;
    *copy = c->d;
    *state = copy;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    Instance *c = (Instance *)comp;
    if (c == NULL || state == NULL) return fmi2Error;
    c->d = *(Data *)state;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    (void)comp;
    if (state != NULL) {
        free(*state);
        *state = NULL;
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size) {
    (void)comp; (void)state;
    *size = sizeof(unsigned) + sizeof(Data);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    unsigned magic = SERIAL_MAGIC;
    (void)comp;
    if (state == NULL || size < sizeof magic + sizeof(Data)) return fmi2Error;
    memcpy(bytes, &magic, sizeof magic);
    memcpy(bytes + sizeof magic, state, sizeof(Data));
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size,
                                               fmi2FMUstate *state) {
    Instance *c = (Instance *)comp;
    unsigned magic;
    Data *copy;
    if (size != sizeof magic + sizeof(Data)) {
        say(c, fmi2Error, "logStatusError", "fmi2DeSerializeFMUstate: %u bytes is not a state of this FMU",
            (unsigned)size);
        return fmi2Error;
    }
    memcpy(&magic, bytes, sizeof magic);
    if (magic != SERIAL_MAGIC) return fmi2Error;
    copy = (Data *)malloc(sizeof(Data));
    if (copy == NULL) return fmi2Error;
    memcpy(copy, bytes + sizeof magic, sizeof(Data));
    *state = copy;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference vu[], size_t nu,
                                                    const fmi2ValueReference vk[], size_t nk,
                                                    const fmi2Real dvk[], fmi2Real dvu[]) {
    (void)vu; (void)nu; (void)vk; (void)nk; (void)dvk; (void)dvu;
    say((Instance *)comp, fmi2Error, "logStatusError", "fmi2GetDirectionalDerivative: not provided");
    return fmi2Error;
}

/* ---------------------------------------------------------------- co-simulation */

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                                   const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)order; (void)value;
    if (n == 0) return fmi2OK;
    say((Instance *)comp, fmi2Error, "logStatusError", "fmi2SetRealInputDerivatives: not provided");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                                    const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)order; (void)value;
    if (n == 0) return fmi2OK;
    say((Instance *)comp, fmi2Error, "logStatusError", "fmi2GetRealOutputDerivatives: not provided");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Instance *c = (Instance *)comp;
    char msg[512] = "";
    int i;
    (void)noSetPrior;
    if (c == NULL) return fmi2Error;
    if (c->d.phase != P_STEP) {
        say(c, fmi2Error, "logStatusError", "fmi2DoStep: only after fmi2ExitInitializationMode");
        return fmi2Error;
    }
    if (c->d.failed) {
        say(c, fmi2Error, "logStatusError", "%s: doStep refused: initialization or an earlier step failed", c->name);
        return fmi2Error;
    }
    if (!(h > 0.0) || !isfinite(h)) {
        say(c, fmi2Error, "logStatusError", "%s: step size must be positive, got %g", c->name, h);
        return fmi2Error;
    }
    for (i = 0; i < N_REAL; i++) {
        if (REAL_KIND[i] == K_INPUT && !isfinite(c->d.r[i])) {
            say(c, fmi2Error, "logStatusError", "%s: input vr %d is %g at t = %g s; step refused", c->name, i,
                c->d.r[i], t);
            return fmi2Discard;
        }
    }
    if (refresh(c, 1) != fmi2OK) return fmi2Discard;
    if (model_step(&c->d, t, h, msg, sizeof msg) != 0) {
        say(c, fmi2Error, "logStatusError", "%s: t = %g s: %s", c->name, t, msg);
        return fmi2Discard;
    }
    c->d.fresh = 0;
    c->d.time = t + h;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component comp) {
    say((Instance *)comp, fmi2Error, "logStatusError", "fmi2CancelStep: doStep never runs asynchronously");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value) {
    (void)comp; (void)s;
    *value = fmi2OK;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value) {
    Instance *c = (Instance *)comp;
    if (c == NULL || s != fmi2LastSuccessfulTime) return fmi2Error;
    *value = c->d.time;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *value) {
    (void)comp; (void)s; (void)value;
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)comp;
    if (s != fmi2Terminated) return fmi2Error;
    *value = fmi2False;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *value) {
    (void)comp; (void)s; (void)value;
    return fmi2Error;
}

#endif
