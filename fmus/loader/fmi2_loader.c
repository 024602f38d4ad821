/*
 * quadfmu's FMI 2.0 loader: the Linux binary of every quadfmu FMU.
 *
 * pythonfmu's library (shipped in the FMU as binaries/linux64/<id>_pythonfmu.so) runs the
 * slave in the Python interpreter of the process, but it has no dependency entry on
 * libpython. This small library is what the host loads as binaries/linux64/<id>.so. On the
 * first fmi2Instantiate it
 *
 *   1. looks for a Python already in the process (Py_IsInitialized in the global scope:
 *      a Python host such as fmpy, or a host started with LD_PRELOAD); if there is one it
 *      is used, so a Python process never gets a second libpython;
 *   2. otherwise loads a libpython with RTLD_GLOBAL, so that pythonfmu's library and the
 *      extension modules Python loads later (math, ...) find its symbols: the one named by
 *      the environment variable QUADFMU_PYTHON (an installation prefix, sys.base_prefix, or
 *      the path of a libpython3.X.so); else, in a standalone FMU, the runtime it carries
 *      (resources/quadfmu-runtime/, named in resources/quadfmu-python.cfg): the loader
 *      compares the glibc it needs with gnu_get_libc_version(), checks the size and
 *      FNV-1a hash of each of its files against the record, loads its libpython and its
 *      boot.so, whose quadfmu_boot starts the interpreter isolated (boot.c); a failure
 *      there is final for the process (one message, fmi2Instantiate returns NULL), and a
 *      further standalone FMU in a process whose interpreter a runtime started puts its
 *      runtime's modules on the path too; else the Python the build recorded in
 *      resources/quadfmu-python.cfg. For QUADFMU_PYTHON and the recorded Python it sets
 *      PYTHONHOME for the interpreter's start-up unless the host has set it (it is
 *      restored once the interpreter runs);
 *   3. loads pythonfmu's library and forwards every fmi2 call to it.
 *
 * fmi2GetTypesPlatform and fmi2GetVersion answer without Python.
 *
 * Exit: pythonfmu's library keeps its interpreter state in a static shared_ptr, destroyed by
 * the exit handlers, and then resets it again from its ELF destructor (_dl_fini): a write
 * into freed heap memory that, depending on the heap's state, aborts the process at exit
 * ("corrupted double-linked list", "free(): corrupted unsorted chunks"). The library cannot
 * be unloaded earlier (its C++ unique symbols make it NODELETE). This loader therefore
 * registers an exit handler after loading it, which runs before the static destructor and
 * calls pythonfmu's own finalizePythonInterpreter: the interpreter is finalized (only by
 * the library that started it) and the later destructors find an empty pointer. An
 * interpreter that a bundled runtime started is not finalized: the process ends with it. The loader
 * is linked with -z nodelete, so that this handler only ever runs at process exit.
 */
#define _GNU_SOURCE
#include <dirent.h>
#include <dlfcn.h>
#include <gnu/libc-version.h>
#include <errno.h>
#include <limits.h>
#include <pthread.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* ------------------------------------------------------------ FMI 2.0 types (ABI) */

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define EXPORT __attribute__((visibility("default")))
#define MSG_LEN 4096

/* ------------------------------------------------------------ the forwarded functions */

#define FMI2_FUNCTIONS(X)                                                                      \
    X(fmi2SetDebugLogging) X(fmi2Instantiate) X(fmi2FreeInstance) X(fmi2SetupExperiment)       \
    X(fmi2EnterInitializationMode) X(fmi2ExitInitializationMode) X(fmi2Terminate) X(fmi2Reset) \
    X(fmi2GetReal) X(fmi2GetInteger) X(fmi2GetBoolean) X(fmi2GetString) X(fmi2SetReal)         \
    X(fmi2SetInteger) X(fmi2SetBoolean) X(fmi2SetString) X(fmi2GetFMUstate)                    \
    X(fmi2SetFMUstate) X(fmi2FreeFMUstate) X(fmi2SerializedFMUstateSize)                       \
    X(fmi2SerializeFMUstate) X(fmi2DeSerializeFMUstate) X(fmi2GetDirectionalDerivative)        \
    X(fmi2SetRealInputDerivatives) X(fmi2GetRealOutputDerivatives) X(fmi2DoStep)               \
    X(fmi2CancelStep) X(fmi2GetStatus) X(fmi2GetRealStatus) X(fmi2GetIntegerStatus)            \
    X(fmi2GetBooleanStatus) X(fmi2GetStringStatus)

#define AS_ENUM(name) IDX_##name,
enum { FMI2_FUNCTIONS(AS_ENUM) N_FUNCTIONS };
#define AS_NAME(name) #name,
static const char *const function_names[N_FUNCTIONS] = {FMI2_FUNCTIONS(AS_NAME)};

static void *table[N_FUNCTIONS];
static void (*finalize_python)(void) = NULL;
static int loaded = 0;
static char load_error[MSG_LEN] = "";
static pthread_mutex_t load_lock = PTHREAD_MUTEX_INITIALIZER;

/* 1 while the loader has set PYTHONHOME (which the host had not) for the interpreter's start-up */
static int home_set = 0;

/* 1 once the bundled runtime failed to start: a half-started interpreter is not tried again */
static int runtime_failed = 0;
static char runtime_error[MSG_LEN] = "";

/* ------------------------------------------------------------ helpers */

/* snprintf that reports truncation (1: the whole text fits) */
__attribute__((format(printf, 3, 4))) static int fmt(char *out, size_t n, const char *format, ...) {
    va_list ap;
    va_start(ap, format);
    int k = vsnprintf(out, n, format, ap);
    va_end(ap);
    return k >= 0 && (size_t)k < n;
}

static int is_file(const char *path) {
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

static int is_dir(const char *path) {
    struct stat st;
    return stat(path, &st) == 0 && S_ISDIR(st.st_mode);
}

static void strip(char *s) {
    size_t n = strlen(s);
    while (n && (s[n - 1] == '\n' || s[n - 1] == '\r' || s[n - 1] == ' ' || s[n - 1] == '\t')) s[--n] = 0;
}

/* key=value lines written by the build; '#' starts a comment line */
#define MAX_CHECKED 64

typedef struct {
    char libpython[PATH_MAX];
    char home[PATH_MAX];
    int minor;                 /* the recorded Python's minor version, 0 if unknown */
    /* the bundled runtime of a standalone FMU (empty: none) */
    char runtime[256];         /* its folder, under resources/ */
    char runtime_lib[256];     /* its libpython, in that folder */
    char runtime_zip[256];     /* its standard-library zip, in that folder */
    int glibc_major, glibc_minor;  /* the glibc it needs */
    int n_checked;             /* files of the runtime with their size and FNV-1a hash */
    char checked[MAX_CHECKED][256];
    long long checked_size[MAX_CHECKED];
    unsigned long long checked_hash[MAX_CHECKED];
} Config;

static void read_config(const char *file, Config *cfg) {
    memset(cfg, 0, sizeof *cfg);
    FILE *fp = fopen(file, "r");
    if (!fp) return;
    char line[PATH_MAX + 64];
    while (fgets(line, sizeof line, fp)) {
        strip(line);
        if (line[0] == '#' || !strchr(line, '=')) continue;
        char *value = strchr(line, '=');
        *value++ = 0;
        if (!strcmp(line, "libpython")) fmt(cfg->libpython, sizeof cfg->libpython, "%s", value);
        else if (!strcmp(line, "home")) fmt(cfg->home, sizeof cfg->home, "%s", value);
        else if (!strcmp(line, "version")) {
            int major = 0, minor = 0;
            if (sscanf(value, "%d.%d", &major, &minor) == 2 && major == 3) cfg->minor = minor;
        }
        else if (!strcmp(line, "runtime")) fmt(cfg->runtime, sizeof cfg->runtime, "%s", value);
        else if (!strcmp(line, "runtime_lib")) fmt(cfg->runtime_lib, sizeof cfg->runtime_lib, "%s", value);
        else if (!strcmp(line, "runtime_zip")) fmt(cfg->runtime_zip, sizeof cfg->runtime_zip, "%s", value);
        else if (!strcmp(line, "glibc")) sscanf(value, "%d.%d", &cfg->glibc_major, &cfg->glibc_minor);
        else if (!strcmp(line, "file") && cfg->n_checked < MAX_CHECKED) {
            /* file=<path in the runtime folder> <size> <hash, hex> */
            int k = cfg->n_checked;
            if (sscanf(value, "%255s %lld %llx", cfg->checked[k], &cfg->checked_size[k],
                       &cfg->checked_hash[k]) == 3)
                cfg->n_checked++;
        }
    }
    fclose(fp);
}

/* the newest libpython3.X.so.1.0 (X >= 10; the recorded X first) in dir */
static int find_libpython_in(const char *dir, int prefer_minor, char *out, size_t n) {
    char path[PATH_MAX];
    if (prefer_minor) {
        fmt(path, sizeof path, "%s/libpython3.%d.so.1.0", dir, prefer_minor);
        if (is_file(path)) return fmt(out, n, "%s", path), 1;
    }
    for (int minor = 40; minor >= 10; minor--) {
        fmt(path, sizeof path, "%s/libpython3.%d.so.1.0", dir, minor);
        if (is_file(path)) return fmt(out, n, "%s", path), 1;
    }
    return 0;
}

/* libpython of an installation prefix: PREFIX/lib, PREFIX/lib64, PREFIX/lib/<multiarch> */
static int find_libpython(const char *prefix, int prefer_minor, char *out, size_t n) {
    char dir[PATH_MAX];
    fmt(dir, sizeof dir, "%s/lib", prefix);
    if (find_libpython_in(dir, prefer_minor, out, n)) return 1;
    fmt(dir, sizeof dir, "%s/lib64", prefix);
    if (find_libpython_in(dir, prefer_minor, out, n)) return 1;
    fmt(dir, sizeof dir, "%s/lib", prefix);
    DIR *d = opendir(dir);
    if (!d) return 0;
    struct dirent *e;
    int found = 0;
    while (!found && (e = readdir(d)) != NULL) {
        if (!strstr(e->d_name, "-linux-")) continue;
        char sub[PATH_MAX];
        fmt(sub, sizeof sub, "%s/%s", dir, e->d_name);
        if (is_dir(sub)) found = find_libpython_in(sub, prefer_minor, out, n);
    }
    closedir(d);
    return found;
}

static void set_home(const char *home) {
    if (!home || !home[0] || getenv("PYTHONHOME")) return;
    if (setenv("PYTHONHOME", home, 1) == 0) home_set = 1;
}

static void restore_home(void) {
    if (home_set) unsetenv("PYTHONHOME");
    home_set = 0;
}

static void at_exit(void) {
    if (finalize_python) finalize_python();
}

/* FNV-1a (64 bit) of a file's bytes and its size; 0 if it cannot be read */
static int file_hash(const char *path, long long *size, unsigned long long *hash) {
    FILE *fp = fopen(path, "rb");
    if (!fp) return 0;
    unsigned long long h = 0xcbf29ce484222325ULL;
    long long n = 0;
    unsigned char buf[65536];
    size_t k;
    while ((k = fread(buf, 1, sizeof buf, fp)) > 0) {
        for (size_t i = 0; i < k; i++) h = (h ^ buf[i]) * 0x100000001b3ULL;
        n += (long long)k;
    }
    int ok = !ferror(fp);
    fclose(fp);
    *size = n;
    *hash = h;
    return ok;
}

#define WHAT_TO_DO "unpack the FMU again or rebuild it (quadfmu build --standalone), or set QUADFMU_PYTHON " \
                   "to the prefix (sys.base_prefix) of a CPython >= 3.10 with a shared libpython"

typedef int BootFn(const char *, const char *, const char *, const char *, char *, size_t);
typedef int ExtendFn(const char *, const char *);

/* a second standalone FMU in a process whose Python a quadfmu runtime started: its runtime's
   modules go on the path too (after the first one's), if it is the same Python version */
static void extend_runtime(const char *root, const Config *cfg) {
    if (!cfg->runtime[0]) return;
    ExtendFn *extend = (ExtendFn *)dlsym(RTLD_DEFAULT, "quadfmu_extend");
    const char *(*version)(void) = (const char *(*)(void))dlsym(RTLD_DEFAULT, "Py_GetVersion");
    if (!extend || !version) return;
    int major = 0, minor = 0;
    if (sscanf(version(), "%d.%d", &major, &minor) != 2 || major != 3 || minor != cfg->minor) return;
    char zip[PATH_MAX], dyn[PATH_MAX];
    if (fmt(zip, sizeof zip, "%s/resources/%s/%s", root, cfg->runtime, cfg->runtime_zip) &&
        fmt(dyn, sizeof dyn, "%s/resources/%s/lib-dynload", root, cfg->runtime))
        extend(zip, dyn);
}

/* start the FMU's own Python (resources/<runtime>/): 0 and a message on failure. With
   have_lib, a libpython is in the process already (preloaded, or loaded by an FMU whose
   runtime then failed) but no interpreter runs: it is started isolated with this runtime's
   modules if it is the runtime's Python version (a second libpython would not work) */
static int start_runtime(const char *root, const Config *cfg, int have_lib) {
    char dir[PATH_MAX], lib[PATH_MAX], zip[PATH_MAX], dyn[PATH_MAX], deps[PATH_MAX], boot[PATH_MAX];
    if (!fmt(dir, sizeof dir, "%s/resources/%s", root, cfg->runtime) ||
        !fmt(lib, sizeof lib, "%s/%s", dir, cfg->runtime_lib) ||
        !fmt(zip, sizeof zip, "%s/%s", dir, cfg->runtime_zip) ||
        !fmt(dyn, sizeof dyn, "%s/lib-dynload", dir) || !fmt(deps, sizeof deps, "%s/deps", dir) ||
        !fmt(boot, sizeof boot, "%s/boot.so", dir)) {
        fmt(load_error, sizeof load_error, "the FMU's path is too long: %s", dir);
        return 0;
    }
    int major = 0, minor = 0;
    const char *host = gnu_get_libc_version();
    if (cfg->glibc_major && (sscanf(host, "%d.%d", &major, &minor) != 2 || major < cfg->glibc_major ||
                             (major == cfg->glibc_major && minor < cfg->glibc_minor))) {
        fmt(load_error, sizeof load_error,
            "the bundled Python of this FMU (%s) needs glibc %d.%d or newer and this host has glibc %s: "
            "run it on a newer Linux, or set QUADFMU_PYTHON to the prefix (sys.base_prefix) of a CPython "
            ">= 3.10 with a shared libpython installed here", lib, cfg->glibc_major, cfg->glibc_minor, host);
        return 0;
    }
    if (!cfg->runtime_lib[0] || !cfg->runtime_zip[0] || cfg->n_checked == 0) {
        fmt(load_error, sizeof load_error, "%s/resources/quadfmu-python.cfg names a bundled Python but not "
            "its files: " WHAT_TO_DO, root);
        return 0;
    }
    for (int i = 0; i < cfg->n_checked; i++) {
        char path[PATH_MAX];
        long long size;
        unsigned long long hash;
        fmt(path, sizeof path, "%s/%s", dir, cfg->checked[i]);
        if (!is_file(path)) {
            fmt(load_error, sizeof load_error, "the bundled Python of this FMU is incomplete: %s is missing; "
                WHAT_TO_DO, path);
            return 0;
        }
        if (!file_hash(path, &size, &hash) || size != cfg->checked_size[i] || hash != cfg->checked_hash[i]) {
            fmt(load_error, sizeof load_error, "the bundled Python of this FMU is damaged: %s differs from the "
                "file the build recorded; " WHAT_TO_DO, path);
            return 0;
        }
    }
    if (have_lib) {
        const char *(*version)(void) = (const char *(*)(void))dlsym(RTLD_DEFAULT, "Py_GetVersion");
        int major = 0, minor = 0;
        if (!version || sscanf(version(), "%d.%d", &major, &minor) != 2 || major != 3 || minor != cfg->minor) {
            const char *v = version ? version() : "unknown";
            fmt(load_error, sizeof load_error, "this process has loaded a libpython (%.*s) that is not the "
                "version of this FMU's bundled Python (3.%d, %s) and runs no interpreter; unload it (LD_PRELOAD?) "
                "or set QUADFMU_PYTHON to the prefix of that Python", (int)strcspn(v, " "), v, cfg->minor, lib);
            return 0;
        }
    } else if (!dlopen(lib, RTLD_NOW | RTLD_GLOBAL)) {
        const char *why = dlerror();
        fmt(load_error, sizeof load_error, "cannot load the bundled libpython %s: %s; " WHAT_TO_DO, lib,
            why ? why : "unknown error");
        return 0;
    }
    runtime_failed = 1;       /* from here on a failure leaves a libpython in the process: final */
    void *b = dlopen(boot, RTLD_NOW | RTLD_GLOBAL);
    BootFn *start = b ? (BootFn *)dlsym(b, "quadfmu_boot") : NULL;
    if (!start) {
        const char *why = dlerror();
        fmt(load_error, sizeof load_error, "cannot load %s: %s; " WHAT_TO_DO, boot, why ? why : "no quadfmu_boot");
        return 0;
    }
    char err[MSG_LEN / 2] = "";
    if (!start(dir, zip, dyn, deps, err, sizeof err)) {
        fmt(load_error, sizeof load_error, "the bundled Python in %s did not start (%s); " WHAT_TO_DO, dir, err);
        return 0;
    }
    runtime_failed = 0;
    return 1;
}

/* Python for this process: the one already there, or the one to load. 0 and a message on failure. */
static int ensure_python(const char *root) {
    int (*is_initialized)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    char cfg_file[PATH_MAX];
    fmt(cfg_file, sizeof cfg_file, "%s/resources/quadfmu-python.cfg", root);
    Config cfg;
    read_config(cfg_file, &cfg);
    const char *env = getenv("QUADFMU_PYTHON");
    if (env && !env[0]) env = NULL;
    if (runtime_failed) {
        fmt(load_error, sizeof load_error, "%s", runtime_error);
        return 0;
    }

    if (is_initialized) {
        /* a Python host, or a libpython preloaded by the host: use it */
        if (!is_initialized() && !env && cfg.runtime[0]) {
            if (start_runtime(root, &cfg, 1)) return 1;
            if (runtime_failed) fmt(runtime_error, sizeof runtime_error, "%s", load_error);
            return 0;
        }
        if (!is_initialized()) {
            if (env && is_dir(env)) set_home(env);
            else {
                Dl_info info;
                char a[PATH_MAX], b[PATH_MAX];
                if (dladdr((void *)is_initialized, &info) && info.dli_fname && cfg.libpython[0] &&
                    realpath(info.dli_fname, a) && realpath(cfg.libpython, b) && !strcmp(a, b))
                    set_home(cfg.home);
            }
        } else {
            extend_runtime(root, &cfg);
        }
        return 1;
    }

    char lib[PATH_MAX] = "";
    const char *home = NULL, *origin;
    if (env) {
        origin = "QUADFMU_PYTHON";
        if (is_dir(env)) {
            if (!find_libpython(env, cfg.minor, lib, sizeof lib)) {
                fmt(load_error, sizeof load_error,
                         "QUADFMU_PYTHON=%s: no libpython3.X.so.1.0 (X >= 10) under %s/lib; set it to the "
                         "prefix (sys.base_prefix) of a CPython >= 3.10 built with a shared libpython",
                         env, env);
                return 0;
            }
            home = env;
        } else {
            fmt(lib, sizeof lib, "%s", env);
        }
    } else if (cfg.runtime[0]) {
        if (start_runtime(root, &cfg, 0)) return 1;
        if (runtime_failed) fmt(runtime_error, sizeof runtime_error, "%s", load_error);
        return 0;
    } else if (cfg.libpython[0]) {
        origin = "the build (resources/quadfmu-python.cfg)";
        fmt(lib, sizeof lib, "%s", cfg.libpython);
        home = cfg.home;
    } else {
        fmt(load_error, sizeof load_error,
                 "no Python in this process and none recorded at build time; set QUADFMU_PYTHON to the "
                 "prefix (sys.base_prefix) of a CPython >= 3.10 with a shared libpython "
                 "(`quadfmu host-env` prints it)");
        return 0;
    }
    if (!dlopen(lib, RTLD_NOW | RTLD_GLOBAL)) {
        const char *why = dlerror();
        fmt(load_error, sizeof load_error,
                 "cannot load libpython %s (from %s): %s; set QUADFMU_PYTHON to the prefix "
                 "(sys.base_prefix) of a CPython >= 3.10 with a shared libpython (`quadfmu host-env` "
                 "prints it)", lib, origin, why ? why : "unknown error");
        return 0;
    }
    set_home(home);
    return 1;
}

static int ensure_loaded(void) {
    if (loaded) return 1;
    load_error[0] = 0;         /* a failed attempt is repeated at the next fmi2Instantiate */
    Dl_info self;
    if (!dladdr((void *)&ensure_loaded, &self) || !self.dli_fname) {
        fmt(load_error, sizeof load_error, "the loader cannot find its own file (dladdr failed)");
        return 0;
    }
    char path[PATH_MAX], dir[PATH_MAX], root[PATH_MAX];
    if (!realpath(self.dli_fname, path)) fmt(path, sizeof path, "%s", self.dli_fname);
    fmt(dir, sizeof dir, "%s", path);
    char *slash = strrchr(dir, '/');
    const char *base = slash ? slash + 1 : dir;
    char stem[PATH_MAX];
    fmt(stem, sizeof stem, "%s", base);
    size_t n = strlen(stem);
    if (n > 3 && !strcmp(stem + n - 3, ".so")) stem[n - 3] = 0;
    if (slash) *slash = 0;
    else fmt(dir, sizeof dir, ".");
    char target[PATH_MAX];
    if (!fmt(root, sizeof root, "%s/../..", dir) ||          /* binaries/linux64/ -> the FMU */
        !fmt(target, sizeof target, "%s/%s_pythonfmu.so", dir, stem)) {
        fmt(load_error, sizeof load_error, "the FMU's path is too long: %s", path);
        return 0;
    }
    char real_root[PATH_MAX];
    if (realpath(root, real_root)) fmt(root, sizeof root, "%s", real_root);

    if (!ensure_python(root)) return 0;

    void *lib = dlopen(target, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        const char *why = dlerror();
        fmt(load_error, sizeof load_error, "cannot load pythonfmu's library %s: %s", target,
                 why ? why : "unknown error");
        restore_home();
        return 0;
    }
    for (int i = 0; i < N_FUNCTIONS; i++) table[i] = dlsym(lib, function_names[i]);
    if (!table[IDX_fmi2Instantiate]) {
        fmt(load_error, sizeof load_error, "%s has no fmi2Instantiate", target);
        restore_home();
        return 0;
    }
    finalize_python = (void (*)(void))dlsym(lib, "finalizePythonInterpreter");
    if (finalize_python) atexit(at_exit);
    loaded = 1;
    return 1;
}

/* ------------------------------------------------------------ FMI 2.0 functions */

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }

EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

typedef fmi2Component fmi2InstantiateFn(fmi2String, fmi2Type, fmi2String, fmi2String,
                                        const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                     fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn) {
    pthread_mutex_lock(&load_lock);
    fmi2Component c = NULL;
    if (ensure_loaded()) {
        c = ((fmi2InstantiateFn *)table[IDX_fmi2Instantiate])(instanceName, fmuType, fmuGUID,
                                                               fmuResourceLocation, functions, visible,
                                                               loggingOn);
        restore_home();      /* the interpreter has started (or failed to): give the host its environment back */
    } else if (functions && functions->logger) {
        /* hosts differ on whether the message is a format string: pass one without '%' */
        for (char *p = load_error; *p; p++)
            if (*p == '%') *p = '_';
        functions->logger(functions->componentEnvironment, instanceName ? instanceName : "", fmi2Error,
                          "logStatusError", load_error);
    } else {
        fprintf(stderr, "quadfmu loader: %s\n", load_error);
    }
    pthread_mutex_unlock(&load_lock);
    return c;
}

#define CALL(type, name, fail, ...)                                                      \
    do {                                                                                 \
        type *f_ = (type *)table[IDX_##name];                                            \
        return f_ ? f_(__VA_ARGS__) : (fail);                                            \
    } while (0)

typedef fmi2Status StatusC(fmi2Component);
typedef fmi2Status StatusLog(fmi2Component, fmi2Boolean, size_t, const fmi2String[]);
typedef fmi2Status StatusSetup(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
typedef fmi2Status GetR(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);
typedef fmi2Status GetI(fmi2Component, const fmi2ValueReference[], size_t, fmi2Integer[]);
typedef fmi2Status GetB(fmi2Component, const fmi2ValueReference[], size_t, fmi2Boolean[]);
typedef fmi2Status GetS(fmi2Component, const fmi2ValueReference[], size_t, fmi2String[]);
typedef fmi2Status SetR(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Real[]);
typedef fmi2Status SetI(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Integer[]);
typedef fmi2Status SetB(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Boolean[]);
typedef fmi2Status SetS(fmi2Component, const fmi2ValueReference[], size_t, const fmi2String[]);
typedef fmi2Status StateGet(fmi2Component, fmi2FMUstate *);
typedef fmi2Status StateSet(fmi2Component, fmi2FMUstate);
typedef fmi2Status StateSize(fmi2Component, fmi2FMUstate, size_t *);
typedef fmi2Status StateSer(fmi2Component, fmi2FMUstate, fmi2Byte[], size_t);
typedef fmi2Status StateDeser(fmi2Component, const fmi2Byte[], size_t, fmi2FMUstate *);
typedef fmi2Status DirDer(fmi2Component, const fmi2ValueReference[], size_t, const fmi2ValueReference[], size_t,
                          const fmi2Real[], fmi2Real[]);
typedef fmi2Status InDer(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Integer[],
                         const fmi2Real[]);
typedef fmi2Status OutDer(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Integer[], fmi2Real[]);
typedef fmi2Status Step(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef fmi2Status StStatus(fmi2Component, const fmi2StatusKind, fmi2Status *);
typedef fmi2Status StReal(fmi2Component, const fmi2StatusKind, fmi2Real *);
typedef fmi2Status StInt(fmi2Component, const fmi2StatusKind, fmi2Integer *);
typedef fmi2Status StBool(fmi2Component, const fmi2StatusKind, fmi2Boolean *);
typedef fmi2Status StStr(fmi2Component, const fmi2StatusKind, fmi2String *);
typedef void FreeC(fmi2Component);

EXPORT void fmi2FreeInstance(fmi2Component c) {
    FreeC *f = (FreeC *)table[IDX_fmi2FreeInstance];
    if (f) f(c);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]) {
    CALL(StatusLog, fmi2SetDebugLogging, fmi2Error, c, on, n, categories);
}
EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                                      fmi2Boolean stopDefined, fmi2Real stop) {
    CALL(StatusSetup, fmi2SetupExperiment, fmi2Error, c, tolDefined, tol, start, stopDefined, stop);
}
EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    CALL(StatusC, fmi2EnterInitializationMode, fmi2Error, c);
}
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    CALL(StatusC, fmi2ExitInitializationMode, fmi2Error, c);
}
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { CALL(StatusC, fmi2Terminate, fmi2Error, c); }
EXPORT fmi2Status fmi2Reset(fmi2Component c) { CALL(StatusC, fmi2Reset, fmi2Error, c); }
EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    CALL(GetR, fmi2GetReal, fmi2Error, c, vr, n, v);
}
EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    CALL(GetI, fmi2GetInteger, fmi2Error, c, vr, n, v);
}
EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    CALL(GetB, fmi2GetBoolean, fmi2Error, c, vr, n, v);
}
EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    CALL(GetS, fmi2GetString, fmi2Error, c, vr, n, v);
}
EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    CALL(SetR, fmi2SetReal, fmi2Error, c, vr, n, v);
}
EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 const fmi2Integer v[]) {
    CALL(SetI, fmi2SetInteger, fmi2Error, c, vr, n, v);
}
EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 const fmi2Boolean v[]) {
    CALL(SetB, fmi2SetBoolean, fmi2Error, c, vr, n, v);
}
EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    CALL(SetS, fmi2SetString, fmi2Error, c, vr, n, v);
}
EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { CALL(StateGet, fmi2GetFMUstate, fmi2Error, c, s); }
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { CALL(StateSet, fmi2SetFMUstate, fmi2Error, c, s); }
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    CALL(StateGet, fmi2FreeFMUstate, fmi2Error, c, s);
}
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    CALL(StateSize, fmi2SerializedFMUstateSize, fmi2Error, c, s, n);
}
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    CALL(StateSer, fmi2SerializeFMUstate, fmi2Error, c, s, b, n);
}
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    CALL(StateDeser, fmi2DeSerializeFMUstate, fmi2Error, c, b, n, s);
}
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vu[], size_t nu,
                                               const fmi2ValueReference vk[], size_t nk, const fmi2Real dk[],
                                               fmi2Real du[]) {
    CALL(DirDer, fmi2GetDirectionalDerivative, fmi2Error, c, vu, nu, vk, nk, dk, du);
}
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                              const fmi2Integer order[], const fmi2Real v[]) {
    CALL(InDer, fmi2SetRealInputDerivatives, fmi2Error, c, vr, n, order, v);
}
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                               const fmi2Integer order[], fmi2Real v[]) {
    CALL(OutDer, fmi2GetRealOutputDerivatives, fmi2Error, c, vr, n, order, v);
}
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    CALL(Step, fmi2DoStep, fmi2Error, c, t, h, noSetPrior);
}
EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { CALL(StatusC, fmi2CancelStep, fmi2Error, c); }
EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    CALL(StStatus, fmi2GetStatus, fmi2Error, c, s, v);
}
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    CALL(StReal, fmi2GetRealStatus, fmi2Error, c, s, v);
}
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    CALL(StInt, fmi2GetIntegerStatus, fmi2Error, c, s, v);
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    CALL(StBool, fmi2GetBooleanStatus, fmi2Error, c, s, v);
}
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    CALL(StStr, fmi2GetStringStatus, fmi2Error, c, s, v);
}
