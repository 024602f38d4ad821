/*
 * The start-up of the Python runtime a standalone quadfmu FMU carries
 * (resources/quadfmu-runtime/boot.so).
 *
 * Compiled at build time against the headers of the building CPython, whose libpython the
 * FMU carries: the loader (fmi2_loader.c) loads that libpython with RTLD_GLOBAL, then this
 * library, and calls quadfmu_boot once, when no Python runs in the process yet. It starts
 * the interpreter isolated (PyConfig_InitIsolatedConfig: no user site, no site module, and
 * PYTHONHOME, PYTHONPATH and every other PYTHON* variable of the host ignored), with its
 * home and its module search path set to the runtime's folder only: the zip of the standard
 * library modules and the folder of the extension modules the FMUs need. The interpreter
 * does not install signal handlers (the host keeps its own). On success it releases the GIL,
 * so that pythonfmu's library, which takes it with PyGILState_Ensure on every call from
 * whatever thread the host calls on, finds a running interpreter and does not start one.
 *
 * quadfmu_extend puts the runtime of a further FMU on the running interpreter's path (at its
 * end), so that a module only that FMU's runtime holds is found too.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <dirent.h>
#include <dlfcn.h>
#include <limits.h>
#include <stdio.h>
#include <string.h>

#define EXPORT __attribute__((visibility("default")))

static int status_error(PyStatus st, const char *what, char *err, size_t n) {
    snprintf(err, n, "%s: %s%s%s", what, st.func ? st.func : "", st.func ? ": " : "",
             st.err_msg ? st.err_msg : "failed");
    return 0;
}

static int append_path(PyConfig *config, const char *path, char *err, size_t n) {
    wchar_t *w = Py_DecodeLocale(path, NULL);
    if (!w) {
        snprintf(err, n, "cannot decode the path %s", path);
        return 0;
    }
    PyStatus st = PyWideStringList_Append(&config->module_search_paths, w);
    PyMem_RawFree(w);
    if (PyStatus_Exception(st)) return status_error(st, "module search path", err, n);
    return 1;
}

/* load every library of deps/ globally, so that the extension modules that need them find
   them by their soname (the dynamic linker reuses a loaded object of the same soname) */
static int load_deps(const char *deps, char *err, size_t n) {
    DIR *d = opendir(deps);
    if (!d) return 1;                                      /* none needed */
    struct dirent *e;
    int ok = 1;
    while (ok && (e = readdir(d)) != NULL) {
        if (e->d_name[0] == '.') continue;
        char path[PATH_MAX];
        snprintf(path, sizeof path, "%s/%s", deps, e->d_name);
        if (!dlopen(path, RTLD_NOW | RTLD_GLOBAL)) {
            const char *why = dlerror();
            snprintf(err, n, "cannot load %s: %s", path, why ? why : "unknown error");
            ok = 0;
        }
    }
    closedir(d);
    return ok;
}

/* 1: the interpreter runs (GIL released); 0: it does not, and err says why */
EXPORT int quadfmu_boot(const char *home, const char *stdlib_zip, const char *dynload, const char *deps,
                        char *err, size_t n) {
    if (Py_IsInitialized()) return 1;
    if (!load_deps(deps, err, n)) return 0;
    PyConfig config;
    PyConfig_InitIsolatedConfig(&config);
    config.site_import = 0;
    config.install_signal_handlers = 0;
    config.pathconfig_warnings = 0;
    config.write_bytecode = 0;
    config.buffered_stdio = 0;
    PyStatus st = PyConfig_SetBytesString(&config, &config.home, home);
    if (PyStatus_Exception(st)) goto fail;
    st = PyConfig_SetBytesString(&config, &config.program_name, "quadfmu-runtime");
    if (PyStatus_Exception(st)) goto fail;
    config.module_search_paths_set = 1;
    if (!append_path(&config, stdlib_zip, err, n) || !append_path(&config, dynload, err, n)) {
        PyConfig_Clear(&config);
        return 0;
    }
    st = Py_InitializeFromConfig(&config);
    PyConfig_Clear(&config);
    if (PyStatus_Exception(st)) return status_error(st, "the bundled Python did not start", err, n);
    PyEval_SaveThread();
    return 1;
fail:
    PyConfig_Clear(&config);
    return status_error(st, "the bundled Python's configuration", err, n);
}

/* append a further runtime's zip and extension folder to sys.path; 1 on success */
EXPORT int quadfmu_extend(const char *stdlib_zip, const char *dynload) {
    if (!Py_IsInitialized()) return 0;
    PyGILState_STATE g = PyGILState_Ensure();
    int ok = 0;
    PyObject *path = PySys_GetObject("path");          /* borrowed */
    if (path && PyList_Check(path)) {
        ok = 1;
        const char *items[2] = {stdlib_zip, dynload};
        for (int i = 0; i < 2; i++) {
            PyObject *s = PyUnicode_DecodeFSDefault(items[i]);
            if (!s) { ok = 0; PyErr_Clear(); break; }
            int has = PySequence_Contains(path, s);
            if (has == 0 && PyList_Append(path, s) != 0) ok = 0;
            if (has < 0) ok = 0;
            Py_DECREF(s);
            if (!ok) { PyErr_Clear(); break; }
        }
    }
    PyGILState_Release(g);
    return ok;
}
