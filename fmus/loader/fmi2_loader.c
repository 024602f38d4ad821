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
 *   3. loads pythonfmu's library and forwards fmi2 calls to it.
 *
 * fmi2GetTypesPlatform and fmi2GetVersion answer without Python.
 *
 * Calls (the second half of this file): the host holds the loader's instance, which holds
 * pythonfmu's. The loader keeps one Python thread state per host thread (pythonfmu alone
 * builds and deletes one at every call from a thread Python never saw). For a slave that
 * announces itself (quadfmu's: the protocol is in quadfmu/fmus/fastpath.py) it keeps a C
 * copy of the slave's values and, once initialization is over, serves fmi2Get/Set of Real,
 * Integer and Boolean values from it; it calls the slave's do_step itself in fmi2DoStep
 * (passing the slave's log on only when it holds something), answers the doSteps that a
 * quiet slave says change nothing, and answers fmi2GetRealStatus / fmi2GetBooleanStatus
 * from what those gave. Everything else, and every call of another slave, goes to
 * pythonfmu: initialization mode, String values, FMU states, reset, and every get or set it
 * does not serve (a refusal then has pythonfmu's and the slave's own status and message).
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
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>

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

/* 1 from the exit handler on: the interpreter is being finalized */
static volatile int python_gone = 0;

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
    python_gone = 1;                 /* no thread's kept thread state is touched from here on */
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

/* ------------------------------------------------------------ Python, called from C
 *
 * The loader is compiled without Python's headers, for any CPython >= 3.10: the functions
 * of the stable ABI it calls are looked up with dlsym once a libpython is in the process.
 * Objects are opaque pointers; references are counted with Py_IncRef / Py_DecRef. */

typedef struct PyObj PyObject;
typedef struct PyTState PyThreadState;
enum { GIL_LOCKED, GIL_UNLOCKED };            /* PyGILState_STATE */

#define PY_FUNCTIONS(X)                                                                        \
    X(int, Py_IsInitialized, (void))                                                           \
    X(int, PyGILState_Ensure, (void))                                                          \
    X(void, PyGILState_Release, (int))                                                         \
    X(PyThreadState *, PyGILState_GetThisThreadState, (void))                                  \
    X(PyThreadState *, PyEval_SaveThread, (void))                                              \
    X(void, PyEval_RestoreThread, (PyThreadState *))                                           \
    X(PyObject *, PySys_GetObject, (const char *))                                             \
    X(PyObject *, PyDict_GetItem, (PyObject *, PyObject *))                                    \
    X(int, PyDict_DelItem, (PyObject *, PyObject *))                                           \
    X(PyObject *, PyLong_FromUnsignedLong, (unsigned long))                                    \
    X(PyObject *, PyLong_FromLong, (long))                                                     \
    X(long, PyLong_AsLong, (PyObject *))                                                       \
    X(PyObject *, PyBool_FromLong, (long))                                                     \
    X(PyObject *, PyFloat_FromDouble, (double))                                                \
    X(double, PyFloat_AsDouble, (PyObject *))                                                  \
    X(int, PyObject_IsTrue, (PyObject *))                                                      \
    X(PyObject *, PyObject_GetAttrString, (PyObject *, const char *))                          \
    X(PyObject *, PyObject_CallNoArgs, (PyObject *))                                           \
    X(PyObject *, PyObject_CallObject, (PyObject *, PyObject *))                               \
    X(PyObject *, PyTuple_New, (ssize_t))                                                      \
    X(int, PyTuple_SetItem, (PyObject *, ssize_t, PyObject *))                                 \
    X(PyObject *, PyTuple_GetItem, (PyObject *, ssize_t))                                      \
    X(ssize_t, PyTuple_Size, (PyObject *))                                                     \
    X(ssize_t, PyList_Size, (PyObject *))                                                      \
    X(PyObject *, PyList_GetItem, (PyObject *, ssize_t))                                       \
    X(int, PyList_SetItem, (PyObject *, ssize_t, PyObject *))                                  \
    X(int, PyList_SetSlice, (PyObject *, ssize_t, ssize_t, PyObject *))                        \
    X(ssize_t, PyBytes_Size, (PyObject *))                                                     \
    X(char *, PyBytes_AsString, (PyObject *))                                                  \
    X(PyObject *, PyUnicode_AsUTF8String, (PyObject *))                                        \
    X(PyObject *, PyObject_Repr, (PyObject *))                                                 \
    X(PyObject *, PyErr_Occurred, (void))                                                      \
    X(void, PyErr_Fetch, (PyObject **, PyObject **, PyObject **))                              \
    X(void, PyErr_Clear, (void))                                                               \
    X(void, Py_IncRef, (PyObject *))                                                           \
    X(void, Py_DecRef, (PyObject *))

#define AS_POINTER(ret, name, args) ret(*name) args;
static struct {
    int ok;                        /* 1: every function was found */
    PY_FUNCTIONS(AS_POINTER)
} py;

static void resolve_python(void) {
    if (py.ok) return;
    int all = 1;
#define RESOLVE(ret, name, args) \
    if (!(*(void **)&py.name = dlsym(RTLD_DEFAULT, #name))) all = 0;
    PY_FUNCTIONS(RESOLVE)
#undef RESOLVE
    py.ok = all;
}

static int python_running(void) { return py.ok && !python_gone && py.Py_IsInitialized(); }

/* ------------------------------------------------------------ one thread state per host thread
 *
 * pythonfmu takes the GIL with PyGILState_Ensure on every call. On a host thread that
 * Python has never seen, that builds a new thread state (with its frame stack: an mmap)
 * and PyGILState_Release deletes it again, call after call. The loader makes one the first
 * time such a thread calls, counted once more so that it outlives each call, and keeps it
 * until the thread ends (a pthread key's destructor) or, on the thread that frees this
 * FMU's last instance, until then. A thread that has a thread state already (a Python
 * thread, the one that started a bundled runtime, or one kept by another FMU's loader)
 * uses that one. */

static pthread_key_t kept_key;
static pthread_once_t kept_once = PTHREAD_ONCE_INIT;

static void drop_thread_state(void *p) {
    PyThreadState *t = (PyThreadState *)p;
    if (!t || !python_running() || py.PyGILState_GetThisThreadState() != t) return;
    py.PyEval_RestoreThread(t);
    py.PyGILState_Release(GIL_UNLOCKED);      /* its last count: cleared, deleted, the GIL released */
}

static void make_key(void) { pthread_key_create(&kept_key, drop_thread_state); }

static void keep_thread_state(void) {
    if (py.PyGILState_GetThisThreadState()) return;
    pthread_once(&kept_once, make_key);
    py.PyGILState_Ensure();                    /* a new thread state, counted once, the GIL taken */
    pthread_setspecific(kept_key, py.PyEval_SaveThread());   /* the GIL released, the count kept */
}

/* the GIL, on this host thread's kept thread state */
static int py_enter(void) {
    keep_thread_state();
    return py.PyGILState_Ensure();
}

static void py_leave(int g) { py.PyGILState_Release(g); }

static void drop_this_threads_state(void) {
    pthread_once(&kept_once, make_key);
    PyThreadState *t = (PyThreadState *)pthread_getspecific(kept_key);
    if (!t) return;
    pthread_setspecific(kept_key, NULL);
    drop_thread_state(t);
}

/* ------------------------------------------------------------ the instance
 *
 * What the host holds is the loader's instance, which holds pythonfmu's. For a slave that
 * announces itself (quadfmu's slaves: quadfmu/fmus/fastpath.py describes the protocol)
 * the loader keeps a C copy of the slave's values, serves fmi2Get/Set of Real, Integer
 * and Boolean values from it once initialization is over, calls the slave's do_step
 * itself and answers the status queries from what that gave; everything else, and every
 * call of any other slave, goes to pythonfmu. */

#define REGISTRY "_quadfmu_fmi2_slaves"

typedef struct {
    fmi2Component inner;                /* pythonfmu's */
    char *name;
    fmi2CallbackFunctions cb;
    int has_cb;
    int logging;                        /* what pythonfmu's logger passes on */
    size_t n_categories;
    char **categories;
    /* the slave's values in C (slave NULL: every call goes to pythonfmu) */
    PyObject *slave, *values, *queue, *do_step, *on_set, *ready_fn;
    PyObject *quiet_fn, *skipped_fn;     /* a slave quiet between known times (else quiet_fn NULL) */
    double quiet_h, quiet_since, quiet_until;   /* doSteps of size quiet_h ending in [since, until) change nothing */
    int skipped;                        /* doSteps were answered here: the slave's time is skipped_to */
    double skipped_to;
    int n, out0;
    int ready;                          /* gets and sets are served here */
    int set_here;                       /* sets were served here since Python was last called */
    char *type;                         /* 'R', 'I', 'B' or 'S' per value reference */
    unsigned char *fixed, *is_dirty;
    double *real;
    int *integer;                       /* Integer and Boolean values */
    fmi2ValueReference *dirty;          /* value references set here, not yet in the slave's list */
    int n_dirty;
    double last_time;                   /* fmi2LastSuccessfulTime */
    int terminate;                      /* fmi2Terminated */
} Instance;

static int live = 0;                    /* instances of this FMU not yet freed */

static void emit(Instance *I, fmi2Status status, const char *category, const char *message) {
    /* what pythonfmu's logger does: with logging on, a message whose category is among the
       ones set by fmi2SetDebugLogging (all, if none was) */
    if (!I->logging || !I->has_cb || !I->cb.logger) return;
    if (I->n_categories) {
        size_t k = 0;
        while (k < I->n_categories && strcmp(I->categories[k], category)) k++;
        if (k == I->n_categories) return;
    }
    I->cb.logger(I->cb.componentEnvironment, I->name, status, category[0] ? category : NULL, message);
}

static void set_categories(Instance *I, size_t n, const fmi2String categories[]) {
    for (size_t k = 0; k < I->n_categories; k++) free(I->categories[k]);
    free(I->categories);
    I->categories = NULL;
    I->n_categories = 0;
    if (!n || !categories) return;
    I->categories = (char **)calloc(n, sizeof(char *));
    if (!I->categories) return;
    for (size_t k = 0; k < n; k++) I->categories[I->n_categories++] = strdup(categories[k] ? categories[k] : "");
}

/* a Python string attribute as UTF-8 into out; "" when absent or not text */
static void attr_text(PyObject *o, const char *name, char *out, size_t n) {
    out[0] = 0;
    PyObject *a = py.PyObject_GetAttrString(o, name);
    PyObject *b = a ? py.PyUnicode_AsUTF8String(a) : NULL;
    const char *s = b ? py.PyBytes_AsString(b) : NULL;
    if (s) fmt(out, n, "%s", s);
    if (b) py.Py_DecRef(b);
    if (a) py.Py_DecRef(a);
    if (py.PyErr_Occurred()) py.PyErr_Clear();
}

/* the slave's log queue to the host's logger, as pythonfmu passes it on (GIL held) */
static void drain(Instance *I) {
    ssize_t n = py.PyList_Size(I->queue);
    if (n <= 0) {
        if (n < 0) py.PyErr_Clear();
        return;
    }
    enum { MESSAGE_MAX = 65536 };
    char *message = (char *)malloc(MESSAGE_MAX), category[256];
    if (!message) return;
    for (ssize_t i = 0; i < n; i++) {
        PyObject *m = py.PyList_GetItem(I->queue, i);
        if (!m) break;
        PyObject *s = py.PyObject_GetAttrString(m, "status");
        long status = s ? py.PyLong_AsLong(s) : (long)fmi2Error;
        if (s) py.Py_DecRef(s);
        attr_text(m, "category", category, sizeof category);
        attr_text(m, "msg", message, MESSAGE_MAX);
        emit(I, (fmi2Status)status, category, message);
    }
    free(message);
    py.PyList_SetSlice(I->queue, 0, n, NULL);
    if (py.PyErr_Occurred()) py.PyErr_Clear();
}

static void release_slave(Instance *I) {
    PyObject **refs[] = {&I->slave, &I->values, &I->queue, &I->do_step, &I->on_set, &I->ready_fn, &I->quiet_fn,
                         &I->skipped_fn};
    for (size_t k = 0; k < sizeof refs / sizeof refs[0]; k++) {
        if (*refs[k]) py.Py_DecRef(*refs[k]);
        *refs[k] = NULL;
    }
    free(I->type);
    free(I->fixed);
    free(I->is_dirty);
    free(I->real);
    free(I->integer);
    free(I->dirty);
    I->type = NULL;
    I->fixed = I->is_dirty = NULL;
    I->real = NULL;
    I->integer = NULL;
    I->dirty = NULL;
    I->n = I->n_dirty = I->ready = I->set_here = I->skipped = 0;
    I->quiet_until = -INFINITY;
}

/* the values of the slave's list from value reference `from` on, into the C copy (GIL held);
   0 when one does not convert (gets and sets then go to the slave) */
static int pull(Instance *I, int from) {
    if (py.PyList_Size(I->values) != I->n) {
        py.PyErr_Clear();
        return 0;
    }
    for (int vr = from; vr < I->n; vr++) {
        char t = I->type[vr];
        if (t == 'S') continue;
        PyObject *x = py.PyList_GetItem(I->values, vr);
        if (!x) return py.PyErr_Clear(), 0;
        if (t == 'R') {
            double d = py.PyFloat_AsDouble(x);
            if (d == -1.0 && py.PyErr_Occurred()) return py.PyErr_Clear(), 0;
            I->real[vr] = d;
        } else if (t == 'I') {
            long l = py.PyLong_AsLong(x);
            if (l == -1 && py.PyErr_Occurred()) return py.PyErr_Clear(), 0;
            I->integer[vr] = (int)l;
        } else {
            int b = py.PyObject_IsTrue(x);
            if (b < 0) return py.PyErr_Clear(), 0;
            I->integer[vr] = b;
        }
    }
    return 1;
}

/* the values set here into the slave's list, and the slave told (GIL held) */
static void push(Instance *I) {
    for (int k = 0; k < I->n_dirty; k++) {
        fmi2ValueReference vr = I->dirty[k];
        char t = I->type[vr];
        PyObject *x = t == 'R' ? py.PyFloat_FromDouble(I->real[vr])
                    : t == 'I' ? py.PyLong_FromLong(I->integer[vr]) : py.PyBool_FromLong(I->integer[vr]);
        if (!x || py.PyList_SetItem(I->values, (ssize_t)vr, x) != 0) py.PyErr_Clear();
        I->is_dirty[vr] = 0;
    }
    I->n_dirty = 0;
    if (I->skipped) {
        I->skipped = 0;
        PyObject *t = py.PyFloat_FromDouble(I->skipped_to);
        PyObject *args = t ? py.PyTuple_New(1) : NULL;
        PyObject *r = NULL;
        if (args) {
            py.PyTuple_SetItem(args, 0, t);
            r = py.PyObject_CallObject(I->skipped_fn, args);
            py.Py_DecRef(args);
        }
        if (r) py.Py_DecRef(r);
        else py.PyErr_Clear();
    }
    if (I->set_here) {
        I->set_here = 0;
        PyObject *r = py.PyObject_CallNoArgs(I->on_set);
        if (r) py.Py_DecRef(r);
        else py.PyErr_Clear();
    }
}

/* after a call into the slave: every value, and whether gets and sets are served here */
static void resync(Instance *I) {
    if (!I->slave) return;
    I->quiet_until = -INFINITY;              /* a doStep in Python says it again */
    PyObject *r = py.PyObject_CallNoArgs(I->ready_fn);
    int ready = r ? py.PyObject_IsTrue(r) : 0;
    if (r) py.Py_DecRef(r);
    if (py.PyErr_Occurred()) py.PyErr_Clear();
    I->ready = ready == 1 && pull(I, 0);
}

/* take the slave pythonfmu has just built on this thread, if it announced itself (GIL held) */
static void attach(Instance *I) {
    PyObject *registry = py.PySys_GetObject(REGISTRY);             /* borrowed */
    PyObject *key = py.PyLong_FromUnsignedLong((unsigned long)pthread_self());
    PyObject *ref = registry && key ? py.PyDict_GetItem(registry, key) : NULL;   /* borrowed */
    PyObject *slave = ref ? py.PyObject_CallNoArgs(ref) : NULL;
    if (ref) py.PyDict_DelItem(registry, key);
    if (key) py.Py_DecRef(key);
    PyObject *layout = NULL, *method = slave ? py.PyObject_GetAttrString(slave, "_fmi2_fast_path") : NULL;
    if (method) {
        layout = py.PyObject_CallNoArgs(method);
        py.Py_DecRef(method);
    }
    if (layout && py.PyTuple_Size(layout) == 8) {
        PyObject *values = py.PyTuple_GetItem(layout, 0), *types = py.PyTuple_GetItem(layout, 1),
                 *fixed = py.PyTuple_GetItem(layout, 2), *out0 = py.PyTuple_GetItem(layout, 3);
        ssize_t n = py.PyList_Size(values);
        long first = py.PyLong_AsLong(out0);
        if (n >= 0 && n < 1000000 && py.PyBytes_Size(types) == n && py.PyBytes_Size(fixed) == n &&
            first >= 0 && first <= n) {
            I->n = (int)n;
            I->out0 = (int)first;
            size_t m = n ? (size_t)n : 1;
            I->type = (char *)malloc(m);
            I->fixed = (unsigned char *)malloc(m);
            I->is_dirty = (unsigned char *)calloc(m, 1);
            I->real = (double *)calloc(m, sizeof(double));
            I->integer = (int *)calloc(m, sizeof(int));
            I->dirty = (fmi2ValueReference *)malloc(m * sizeof(fmi2ValueReference));
            I->slave = slave;
            slave = NULL;
            I->values = values;
            I->on_set = py.PyTuple_GetItem(layout, 4);
            I->ready_fn = py.PyTuple_GetItem(layout, 5);
            I->quiet_fn = py.PyTuple_GetItem(layout, 6);
            I->skipped_fn = py.PyTuple_GetItem(layout, 7);
            if (py.PyObject_IsTrue(I->quiet_fn) != 1) I->quiet_fn = NULL;     /* None: never quiet */
            py.Py_IncRef(I->values);
            py.Py_IncRef(I->on_set);
            py.Py_IncRef(I->ready_fn);
            py.Py_IncRef(I->skipped_fn);
            if (I->quiet_fn) py.Py_IncRef(I->quiet_fn);
            I->queue = py.PyObject_GetAttrString(I->slave, "log_queue");
            I->do_step = py.PyObject_GetAttrString(I->slave, "do_step");
            if (I->type && I->fixed && I->is_dirty && I->real && I->integer && I->dirty && I->queue &&
                I->do_step) {
                memcpy(I->type, py.PyBytes_AsString(types), (size_t)n);
                memcpy(I->fixed, py.PyBytes_AsString(fixed), (size_t)n);
            } else {
                release_slave(I);
            }
        }
    }
    if (layout) py.Py_DecRef(layout);
    if (slave) py.Py_DecRef(slave);
    if (py.PyErr_Occurred()) py.PyErr_Clear();
    resync(I);
}

/* before pythonfmu builds a slave on this thread: no announcement left from another one */
static void forget_announcement(void) {
    PyObject *registry = py.PySys_GetObject(REGISTRY);
    if (!registry) return;
    PyObject *key = py.PyLong_FromUnsignedLong((unsigned long)pthread_self());
    if (key && py.PyDict_GetItem(registry, key)) py.PyDict_DelItem(registry, key);
    if (key) py.Py_DecRef(key);
    if (py.PyErr_Occurred()) py.PyErr_Clear();
}

/* around a call that goes to pythonfmu */
static int slow_enter(Instance *I) {
    if (I->slave) {
        int g = py_enter();
        push(I);
        return g;
    }
    if (python_running()) keep_thread_state();
    return -1;
}

static void slow_leave(Instance *I, int g) {
    if (g < 0) return;
    resync(I);
    py_leave(g);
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
    Instance *I = NULL;
    if (ensure_loaded()) {
        resolve_python();
        if (python_running()) {
            int g = py_enter();
            forget_announcement();
            py_leave(g);
        }
        fmi2Component c = ((fmi2InstantiateFn *)table[IDX_fmi2Instantiate])(instanceName, fmuType, fmuGUID,
                                                                             fmuResourceLocation, functions,
                                                                             visible, loggingOn);
        restore_home();      /* the interpreter has started (or failed to): give the host its environment back */
        if (c) {
            I = (Instance *)calloc(1, sizeof *I);
            if (!I) {
                ((void (*)(fmi2Component))table[IDX_fmi2FreeInstance])(c);
            } else {
                I->inner = c;
                I->name = strdup(instanceName ? instanceName : "");
                if (functions) I->cb = *functions, I->has_cb = 1;
                I->logging = loggingOn != 0;
                I->last_time = NAN;
                live++;
                resolve_python();
                if (python_running()) {
                    int g = py_enter();
                    attach(I);
                    py_leave(g);
                }
            }
        }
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
    return I;
}

typedef fmi2Status StatusC(fmi2Component);
typedef fmi2Status StatusLog(fmi2Component, fmi2Boolean, size_t, const fmi2String[]);
typedef fmi2Status StatusSetup(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
typedef fmi2Status GetR(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);
typedef fmi2Status GetI(fmi2Component, const fmi2ValueReference[], size_t, fmi2Integer[]);
typedef fmi2Status GetS(fmi2Component, const fmi2ValueReference[], size_t, fmi2String[]);
typedef fmi2Status SetR(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Real[]);
typedef fmi2Status SetI(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Integer[]);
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

/* a call that goes to pythonfmu, with the slave's values in step before and after it */
#define FORWARD(type, name, ...)                                                           \
    do {                                                                                   \
        Instance *I_ = (Instance *)c;                                                      \
        type *f_ = (type *)table[IDX_##name];                                              \
        if (!I_ || !f_) return fmi2Error;                                                  \
        int g_ = slow_enter(I_);                                                           \
        fmi2Status s_ = f_(I_->inner, __VA_ARGS__);                                        \
        slow_leave(I_, g_);                                                                \
        return s_;                                                                         \
    } while (0)

#define FORWARD0(name)                                                                     \
    do {                                                                                   \
        Instance *I_ = (Instance *)c;                                                      \
        StatusC *f_ = (StatusC *)table[IDX_##name];                                        \
        if (!I_ || !f_) return fmi2Error;                                                  \
        int g_ = slow_enter(I_);                                                           \
        fmi2Status s_ = f_(I_->inner);                                                     \
        slow_leave(I_, g_);                                                                \
        return s_;                                                                         \
    } while (0)

EXPORT void fmi2FreeInstance(fmi2Component c) {
    Instance *I = (Instance *)c;
    FreeC *f = (FreeC *)table[IDX_fmi2FreeInstance];
    if (!I || !f) return;
    if (I->slave) {
        int g = py_enter();
        release_slave(I);
        py_leave(g);
    } else if (python_running()) {
        keep_thread_state();
    }
    f(I->inner);
    set_categories(I, 0, NULL);
    free(I->name);
    free(I);
    pthread_mutex_lock(&load_lock);
    int last = --live == 0;
    pthread_mutex_unlock(&load_lock);
    if (last && python_running()) drop_this_threads_state();
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]) {
    Instance *I = (Instance *)c;
    if (I) {
        I->logging = on != 0;
        set_categories(I, n, categories);
    }
    FORWARD(StatusLog, fmi2SetDebugLogging, on, n, categories);
}
EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                                      fmi2Boolean stopDefined, fmi2Real stop) {
    FORWARD(StatusSetup, fmi2SetupExperiment, tolDefined, tol, start, stopDefined, stop);
}
EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { FORWARD0(fmi2EnterInitializationMode); }
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) { FORWARD0(fmi2ExitInitializationMode); }
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { FORWARD0(fmi2Terminate); }

EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    Instance *I = (Instance *)c;
    StatusC *f = (StatusC *)table[IDX_fmi2Reset];
    if (!I || !f) return fmi2Error;
    if (!I->slave) {
        if (python_running()) keep_thread_state();
        return f(I->inner);
    }
    int g = py_enter();
    push(I);
    forget_announcement();
    fmi2Status s = f(I->inner);          /* pythonfmu builds a new slave */
    release_slave(I);
    attach(I);
    py_leave(g);
    return s;
}

/* ---- gets and sets: from the C copy once initialization is over ---- */

static int served_here(const Instance *I, char t, const fmi2ValueReference vr[], size_t n, int set) {
    if (!I->ready || (n && !vr)) return 0;
    for (size_t i = 0; i < n; i++)
        if (vr[i] >= (fmi2ValueReference)I->n || I->type[vr[i]] != t || (set && I->fixed[vr[i]])) return 0;
    return 1;
}

static void mark_set(Instance *I, fmi2ValueReference vr) {
    if (!I->is_dirty[vr]) {
        I->is_dirty[vr] = 1;
        I->dirty[I->n_dirty++] = vr;
    }
}

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Instance *I = (Instance *)c;
    if (I && served_here(I, 'R', vr, n, 0) && (v || !n)) {
        for (size_t i = 0; i < n; i++) v[i] = I->real[vr[i]];
        return fmi2OK;
    }
    FORWARD(GetR, fmi2GetReal, vr, n, v);
}
EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    Instance *I = (Instance *)c;
    if (I && served_here(I, 'I', vr, n, 0) && (v || !n)) {
        for (size_t i = 0; i < n; i++) v[i] = I->integer[vr[i]];
        return fmi2OK;
    }
    FORWARD(GetI, fmi2GetInteger, vr, n, v);
}
EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    Instance *I = (Instance *)c;
    if (I && served_here(I, 'B', vr, n, 0) && (v || !n)) {
        for (size_t i = 0; i < n; i++) v[i] = I->integer[vr[i]];
        return fmi2OK;
    }
    FORWARD(GetI, fmi2GetBoolean, vr, n, v);
}
EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    FORWARD(GetS, fmi2GetString, vr, n, v);
}
EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Instance *I = (Instance *)c;
    if (I && served_here(I, 'R', vr, n, 1) && (v || !n)) {
        for (size_t i = 0; i < n; i++) {
            I->real[vr[i]] = v[i];
            mark_set(I, vr[i]);
        }
        I->set_here = 1;
        return fmi2OK;
    }
    FORWARD(SetR, fmi2SetReal, vr, n, v);
}
EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 const fmi2Integer v[]) {
    Instance *I = (Instance *)c;
    if (I && served_here(I, 'I', vr, n, 1) && (v || !n)) {
        for (size_t i = 0; i < n; i++) {
            I->integer[vr[i]] = v[i];
            mark_set(I, vr[i]);
        }
        I->set_here = 1;
        return fmi2OK;
    }
    FORWARD(SetI, fmi2SetInteger, vr, n, v);
}
EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 const fmi2Boolean v[]) {
    Instance *I = (Instance *)c;
    if (I && served_here(I, 'B', vr, n, 1) && (v || !n)) {
        for (size_t i = 0; i < n; i++) {
            I->integer[vr[i]] = v[i] != 0;
            mark_set(I, vr[i]);
        }
        I->set_here = 1;
        return fmi2OK;
    }
    FORWARD(SetI, fmi2SetBoolean, vr, n, v);
}
EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    FORWARD(SetS, fmi2SetString, vr, n, v);
}

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { FORWARD(StateGet, fmi2GetFMUstate, s); }
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { FORWARD(StateSet, fmi2SetFMUstate, s); }
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { FORWARD(StateGet, fmi2FreeFMUstate, s); }
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    FORWARD(StateSize, fmi2SerializedFMUstateSize, s, n);
}
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    FORWARD(StateSer, fmi2SerializeFMUstate, s, b, n);
}
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    FORWARD(StateDeser, fmi2DeSerializeFMUstate, b, n, s);
}
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vu[], size_t nu,
                                               const fmi2ValueReference vk[], size_t nk, const fmi2Real dk[],
                                               fmi2Real du[]) {
    FORWARD(DirDer, fmi2GetDirectionalDerivative, vu, nu, vk, nk, dk, du);
}
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                              const fmi2Integer order[], const fmi2Real v[]) {
    FORWARD(InDer, fmi2SetRealInputDerivatives, vr, n, order, v);
}
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                               const fmi2Integer order[], fmi2Real v[]) {
    FORWARD(OutDer, fmi2GetRealOutputDerivatives, vr, n, order, v);
}

/* ---- doStep: the slave's do_step called here, its log passed on only when it holds something ---- */

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Instance *I = (Instance *)c;
    if (!I) return fmi2Error;
    if (!I->slave) FORWARD(Step, fmi2DoStep, t, h, noSetPrior);
    if (I->quiet_fn && I->ready && !I->n_dirty && !I->set_here && h == I->quiet_h && I->quiet_since <= t + h &&
        t + h < I->quiet_until) {
        /* a step of a quiet slave that changes nothing but its time: answered here */
        I->last_time = I->skipped_to = t + h;
        I->skipped = 1;
        return fmi2OK;
    }
    int g = py_enter();
    push(I);
    PyObject *args = py.PyTuple_New(2), *r = NULL;
    if (args) {
        py.PyTuple_SetItem(args, 0, py.PyFloat_FromDouble(t));
        py.PyTuple_SetItem(args, 1, py.PyFloat_FromDouble(h));
        r = py.PyObject_CallObject(I->do_step, args);
        py.Py_DecRef(args);
    }
    if (!r) {
        /* what pythonfmu reports for an exception in do_step (the slaves catch their own) */
        PyObject *type = NULL, *value = NULL, *tb = NULL;
        py.PyErr_Fetch(&type, &value, &tb);
        char text[4096] = "unknown error";
        PyObject *repr = value ? py.PyObject_Repr(value) : NULL;
        PyObject *utf8 = repr ? py.PyUnicode_AsUTF8String(repr) : NULL;
        const char *s = utf8 ? py.PyBytes_AsString(utf8) : NULL;
        if (s) fmt(text, sizeof text, "%s", s);
        PyObject *drop[] = {utf8, repr, type, value, tb};
        for (size_t k = 0; k < 5; k++)
            if (drop[k]) py.Py_DecRef(drop[k]);
        py.PyErr_Clear();
        drain(I);
        char message[4200];
        fmt(message, sizeof message, "Fatal py exception encountered: [doStep] PyObject_CallMethod\n%s", text);
        emit(I, fmi2Fatal, "", message);
        py_leave(g);
        return fmi2Fatal;
    }
    int ok = py.PyObject_IsTrue(r) != 0;
    py.Py_DecRef(r);
    drain(I);
    if (I->ready && !pull(I, I->out0)) I->ready = 0;
    I->quiet_until = -INFINITY;
    if (ok && I->quiet_fn) {
        PyObject *arg = py.PyFloat_FromDouble(h), *args = arg ? py.PyTuple_New(1) : NULL, *q = NULL;
        if (args) {
            py.PyTuple_SetItem(args, 0, arg);
            q = py.PyObject_CallObject(I->quiet_fn, args);
            py.Py_DecRef(args);
        }
        double since = q && py.PyTuple_Size(q) == 2 ? py.PyFloat_AsDouble(py.PyTuple_GetItem(q, 0)) : NAN;
        double until = q && py.PyTuple_Size(q) == 2 ? py.PyFloat_AsDouble(py.PyTuple_GetItem(q, 1)) : NAN;
        if (q) py.Py_DecRef(q);
        if (!py.PyErr_Occurred() && since == since && until == until) {
            I->quiet_h = h;
            I->quiet_since = since;
            I->quiet_until = until;
        }
    }
    if (py.PyErr_Occurred()) py.PyErr_Clear();
    py_leave(g);
    (void)noSetPrior;
    if (ok) {
        I->last_time = t + h;
        return fmi2OK;
    }
    I->last_time = t;
    I->terminate = 1;
    return fmi2Discard;
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { FORWARD0(fmi2CancelStep); }
EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    FORWARD(StStatus, fmi2GetStatus, s, v);
}
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    Instance *I = (Instance *)c;
    if (I && I->slave) {          /* the doSteps were the loader's: what pythonfmu would answer */
        if (s == fmi2LastSuccessfulTime && v) {
            *v = I->last_time;
            return fmi2OK;
        }
        emit(I, fmi2Discard, "", "Invalid status inquiry for fmi2GetRealStatus");
        return fmi2Discard;
    }
    FORWARD(StReal, fmi2GetRealStatus, s, v);
}
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    FORWARD(StInt, fmi2GetIntegerStatus, s, v);
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    Instance *I = (Instance *)c;
    if (I && I->slave) {
        if (s == fmi2Terminated && v) {
            *v = I->terminate ? 1 : 0;
            return fmi2OK;
        }
        emit(I, fmi2Discard, "", "FMI function not supported: fmi2GetBooleanStatus");
        return fmi2Discard;
    }
    FORWARD(StBool, fmi2GetBooleanStatus, s, v);
}
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    FORWARD(StStr, fmi2GetStringStatus, s, v);
}
