/*
 * Times what a fresh host process waits for before the first step of an FMI 2.0
 * co-simulation FMU:
 *
 *     fmi_first_step LIBRARY RESOURCE_URI GUID
 *
 * loads LIBRARY (dlopen), then measures the wall time from fmi2Instantiate to the return of
 * the first fmi2DoStep (0.01 s), with fmi2SetupExperiment, fmi2EnterInitializationMode and
 * fmi2ExitInitializationMode between them and the start values as inputs. Prints
 *
 *     first_step_ms T
 *
 * and exits 0, or prints "failed CALL" and exits 3. It frees the instance, unloads the
 * library and returns from main.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env; (void)name; (void)category;
    fprintf(stderr, "log %d %s\n", (int)status, message);
}

static double now_ms(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

#define LOOKUP(var, type, name)                                  \
    type *var = (type *)dlsym(lib, name);                        \
    if (!var) { printf("failed dlsym %s\n", name); return 3; }

int main(int argc, char **argv) {
    if (argc != 4) {
        fprintf(stderr, "usage: fmi_first_step LIBRARY RESOURCE_URI GUID\n");
        return 2;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { printf("failed dlopen %s\n", dlerror()); return 3; }
    LOOKUP(instantiate, fmi2InstantiateTYPE, "fmi2Instantiate")
    LOOKUP(setup, fmi2SetupExperimentTYPE, "fmi2SetupExperiment")
    LOOKUP(enter, fmi2EnterInitializationModeTYPE, "fmi2EnterInitializationMode")
    LOOKUP(exit_init, fmi2ExitInitializationModeTYPE, "fmi2ExitInitializationMode")
    LOOKUP(do_step, fmi2DoStepTYPE, "fmi2DoStep")
    LOOKUP(terminate, fmi2TerminateTYPE, "fmi2Terminate")
    LOOKUP(free_instance, fmi2FreeInstanceTYPE, "fmi2FreeInstance")
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    double t0 = now_ms();
    fmi2Component c = instantiate("timed", fmi2CoSimulation, argv[3], argv[2], &cb, fmi2False, fmi2False);
    if (!c) { printf("failed fmi2Instantiate\n"); return 3; }
    if (setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning) { printf("failed fmi2SetupExperiment\n"); return 3; }
    if (enter(c) > fmi2Warning) { printf("failed fmi2EnterInitializationMode\n"); return 3; }
    if (exit_init(c) > fmi2Warning) { printf("failed fmi2ExitInitializationMode\n"); return 3; }
    if (do_step(c, 0.0, 0.01, fmi2True) > fmi2Warning) { printf("failed fmi2DoStep\n"); return 3; }
    double t1 = now_ms();
    printf("first_step_ms %.3f\n", t1 - t0);
    terminate(c);
    free_instance(c);
    dlclose(lib);
    return 0;
}
