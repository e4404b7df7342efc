/* A minimal FMI 2.0 co-simulation master in plain C, for testing that
 * StzGouge.fmu runs in a host that is not Python (the FMU's binary then needs
 * libpython loaded into the process, e.g. by LD_PRELOAD).
 *
 * usage: master BINARY RESOURCE_URI GUID DT N_STEPS N_CELLS_VR N_CELLS
 *               RATE_VR RATE RHO_VR RHO OUT_VR [OUT_VR ...]
 * prints one CSV line per communication point: time, then the outputs.
 * Exit status: 0 on success, 2 on a usage error, 3 when the FMU refuses a call.
 * It ends with _exit() after freeing the instance (see the comment there).
 */
#include <stdarg.h>
#include <unistd.h>

#include "common.h"

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                     const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*SetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean,
                                      fmi2Real);
typedef fmi2Status (*OneArg)(fmi2Component);
typedef fmi2Status (*SetReal)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Real *);
typedef fmi2Status (*GetReal)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*SetInteger)(fmi2Component, const fmi2ValueReference *, size_t,
                                 const fmi2Integer *);
typedef fmi2Status (*DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef void (*FreeInstance)(fmi2Component);

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    va_list ap;
    (void)env;
    va_start(ap, message);
    fprintf(stderr, "[%s] %s status %d: ", name, category, (int)status);
    vfprintf(stderr, message, ap);
    fprintf(stderr, "\n");
    va_end(ap);
}

int main(int argc, char **argv) {
    if (argc < 13) {
        fprintf(stderr, "usage: %s BINARY RESOURCE_URI GUID DT N_STEPS N_CELLS_VR N_CELLS "
                        "RATE_VR RATE RHO_VR RHO OUT_VR...\n", argv[0]);
        return 2;
    }
    void *lib = open_library(argv[1]);
    double dt = atof(argv[4]);
    int n_steps = atoi(argv[5]);
    fmi2ValueReference vr_cells = (fmi2ValueReference)strtoul(argv[6], NULL, 10);
    fmi2Integer n_cells = atoi(argv[7]);
    fmi2ValueReference vr_in[2] = {(fmi2ValueReference)strtoul(argv[8], NULL, 10),
                                   (fmi2ValueReference)strtoul(argv[10], NULL, 10)};
    fmi2Real in[2] = {atof(argv[9]), atof(argv[11])};
    int n_out = argc - 12;
    fmi2ValueReference *vr_out = malloc(sizeof *vr_out * n_out);
    fmi2Real *out = malloc(sizeof *out * n_out);
    for (int i = 0; i < n_out; i++) vr_out[i] = (fmi2ValueReference)strtoul(argv[12 + i], NULL, 10);

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    Instantiate instantiate = (Instantiate)sym(lib, "fmi2Instantiate");
    fmi2Component c = instantiate("c-master", fmi2CoSimulation, argv[3], argv[2], &cb, 0, 1);
    if (!c) {
        fprintf(stderr, "fmi2Instantiate failed\n");
        return 3;
    }
    CHECK(((SetupExperiment)sym(lib, "fmi2SetupExperiment"))(c, 0, 0.0, 0.0, 0, 0.0));
    CHECK(((OneArg)sym(lib, "fmi2EnterInitializationMode"))(c));
    CHECK(((SetInteger)sym(lib, "fmi2SetInteger"))(c, &vr_cells, 1, &n_cells));
    CHECK(((SetReal)sym(lib, "fmi2SetReal"))(c, vr_in, 2, in));
    CHECK(((OneArg)sym(lib, "fmi2ExitInitializationMode"))(c));
    DoStep do_step = (DoStep)sym(lib, "fmi2DoStep");
    GetReal get_real = (GetReal)sym(lib, "fmi2GetReal");
    double t = 0.0;
    for (int k = 0; k <= n_steps; k++) {
        CHECK(get_real(c, vr_out, n_out, out));
        printf("%.17g", t);
        for (int i = 0; i < n_out; i++) printf(",%.17g", out[i]);
        printf("\n");
        if (k == n_steps) break;
        CHECK(do_step(c, t, dt, 1));
        t = (k + 1) * dt;
    }
    CHECK(((OneArg)sym(lib, "fmi2Terminate"))(c));
    ((FreeInstance)sym(lib, "fmi2FreeInstance"))(c);
    free(vr_out);
    free(out);
    /* Leave without running the process's exit handlers: pythonfmu 0.7 finalizes
     * the embedded interpreter from a static destructor at exit, and SciPy's
     * uarray extension (imported by scipy.integrate) can crash in Py_FinalizeEx
     * there. Every result has been written by now; docs/fmu.md describes this. */
    fflush(stdout);
    _exit(0);
}
