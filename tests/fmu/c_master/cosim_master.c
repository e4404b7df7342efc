/* A plain C FMI 2.0 co-simulation master (no Python anywhere): the gouge FMU on
 * the spring-block loader FMU with the coupling of fmu/cosim.py (each step the
 * loader gets the gouge's stress at t and steps, then the gouge gets the
 * loader's strain rate for the same step and steps).
 *
 * usage: cosim_master GOUGE_SO GOUGE_URI GOUGE_GUID LOADER_SO LOADER_URI LOADER_GUID DT N_STEPS
 *            G_STRESS_VR G_RATE_IN_VR L_STRESS_IN_VR L_RATE_VR [SET ...] [OUT ...]
 *   SET: gR:VR=VALUE, gI:VR=VALUE, gS:VR=TEXT (gouge), lR:VR=VALUE (loader)
 *   OUT: og:VR or ol:VR, the columns printed after the time, in order
 * prints one CSV line per communication point.  With MAPS_OUT set, the
 * process's memory map is copied there after the run (the loaded libraries);
 * with CYCLES=n, both FMUs are first instantiated and freed n times.
 * Exit status: 0 on success, 2 on a usage error, 3 when an FMU refuses a call.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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

typedef struct {
    void *lib;
    fmi2Component (*instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String, const fmi2CallbackFunctions *,
                                 fmi2Boolean, fmi2Boolean);
    fmi2Status (*setup)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
    fmi2Status (*enter)(fmi2Component);
    fmi2Status (*exit_)(fmi2Component);
    fmi2Status (*terminate)(fmi2Component);
    void (*free_)(fmi2Component);
    fmi2Status (*set_real)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Real *);
    fmi2Status (*get_real)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
    fmi2Status (*set_integer)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Integer *);
    fmi2Status (*set_string)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2String *);
    fmi2Status (*do_step)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
    fmi2Component c;
} fmu;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    va_list ap;
    (void)env;
    va_start(ap, message);
    fprintf(stderr, "[%s] %s status %d: ", name, category, (int)status);
    vfprintf(stderr, message, ap);
    fprintf(stderr, "\n");
    va_end(ap);
}

static void *sym(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "missing symbol %s\n", name);
        exit(3);
    }
    return f;
}

static void load(fmu *f, const char *path) {
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        exit(3);
    }
    *(void **)&f->instantiate = sym(f->lib, "fmi2Instantiate");
    *(void **)&f->setup = sym(f->lib, "fmi2SetupExperiment");
    *(void **)&f->enter = sym(f->lib, "fmi2EnterInitializationMode");
    *(void **)&f->exit_ = sym(f->lib, "fmi2ExitInitializationMode");
    *(void **)&f->terminate = sym(f->lib, "fmi2Terminate");
    *(void **)&f->free_ = sym(f->lib, "fmi2FreeInstance");
    *(void **)&f->set_real = sym(f->lib, "fmi2SetReal");
    *(void **)&f->get_real = sym(f->lib, "fmi2GetReal");
    *(void **)&f->set_integer = sym(f->lib, "fmi2SetInteger");
    *(void **)&f->set_string = sym(f->lib, "fmi2SetString");
    *(void **)&f->do_step = sym(f->lib, "fmi2DoStep");
}

#define CHECK(call)                                                  \
    do {                                                             \
        fmi2Status s_ = (call);                                      \
        if (s_ != fmi2OK) {                                          \
            fprintf(stderr, "%s returned status %d\n", #call, s_);   \
            return 3;                                                \
        }                                                            \
    } while (0)

static const fmi2CallbackFunctions CALLBACKS = {logger, calloc, free, NULL, NULL};

int main(int argc, char **argv) {
    fmu g, l;
    int i, k, n_steps, n_out = 0, cycles;
    double dt, t = 0.0;
    fmi2ValueReference vr_g_stress, vr_g_rate_in, vr_l_stress_in, vr_l_rate;
    char out_which[64];
    fmi2ValueReference out_vr[64];
    const char *maps = getenv("MAPS_OUT"), *cyc = getenv("CYCLES");
    if (argc < 13) {
        fprintf(stderr, "usage: %s GOUGE_SO GOUGE_URI GOUGE_GUID LOADER_SO LOADER_URI LOADER_GUID DT N_STEPS "
                        "G_STRESS_VR G_RATE_IN_VR L_STRESS_IN_VR L_RATE_VR [SET...] [OUT...]\n", argv[0]);
        return 2;
    }
    load(&g, argv[1]);
    load(&l, argv[4]);
    dt = atof(argv[7]);
    n_steps = atoi(argv[8]);
    vr_g_stress = (fmi2ValueReference)strtoul(argv[9], NULL, 10);
    vr_g_rate_in = (fmi2ValueReference)strtoul(argv[10], NULL, 10);
    vr_l_stress_in = (fmi2ValueReference)strtoul(argv[11], NULL, 10);
    vr_l_rate = (fmi2ValueReference)strtoul(argv[12], NULL, 10);
    cycles = cyc ? atoi(cyc) : 0;
    for (i = 0; i < cycles; i++) { /* instantiate and free, for the leak check */
        fmi2Component a = g.instantiate("cycle", fmi2CoSimulation, argv[3], argv[2], &CALLBACKS, 0, 0);
        fmi2Component b = l.instantiate("cycle", fmi2CoSimulation, argv[6], argv[5], &CALLBACKS, 0, 0);
        if (!a || !b) return 3;
        g.free_(a);
        l.free_(b);
    }
    g.c = g.instantiate("gouge", fmi2CoSimulation, argv[3], argv[2], &CALLBACKS, 0, 0);
    l.c = l.instantiate("loader", fmi2CoSimulation, argv[6], argv[5], &CALLBACKS, 0, 0);
    if (!g.c || !l.c) {
        fprintf(stderr, "fmi2Instantiate failed\n");
        return 3;
    }
    CHECK(g.setup(g.c, 0, 0.0, 0.0, 0, 0.0));
    CHECK(l.setup(l.c, 0, 0.0, 0.0, 0, 0.0));
    for (i = 13; i < argc; i++) {
        const char *a = argv[i];
        fmu *f = a[0] == 'g' ? &g : &l;
        unsigned vr;
        char *eq = strchr(a, '=');
        if (a[0] == 'o' && n_out < 64) {
            out_which[n_out] = a[1];
            out_vr[n_out++] = (fmi2ValueReference)strtoul(a + 3, NULL, 10);
            continue;
        }
        if (!eq || strlen(a) < 4 || a[2] != ':') {
            fprintf(stderr, "bad argument %s\n", a);
            return 2;
        }
        vr = (unsigned)strtoul(a + 3, NULL, 10);
        if (a[1] == 'R') {
            double v = atof(eq + 1);
            CHECK(f->set_real(f->c, &vr, 1, &v));
        } else if (a[1] == 'I') {
            int v = atoi(eq + 1);
            CHECK(f->set_integer(f->c, &vr, 1, &v));
        } else {
            const char *v = eq + 1;
            CHECK(f->set_string(f->c, &vr, 1, &v));
        }
    }
    CHECK(g.enter(g.c));
    CHECK(g.exit_(g.c));
    CHECK(l.enter(l.c));
    CHECK(l.exit_(l.c));
    for (k = 0; k <= n_steps; k++) {
        double v, next;
        printf("%.17g", t);
        for (i = 0; i < n_out; i++) {
            fmu *f = out_which[i] == 'g' ? &g : &l;
            CHECK(f->get_real(f->c, &out_vr[i], 1, &v));
            printf(",%.17g", v);
        }
        printf("\n");
        if (k == n_steps) break;
        next = (k + 1) * dt;
        CHECK(g.get_real(g.c, &vr_g_stress, 1, &v));
        CHECK(l.set_real(l.c, &vr_l_stress_in, 1, &v));
        CHECK(l.do_step(l.c, t, next - t, 1));
        CHECK(l.get_real(l.c, &vr_l_rate, 1, &v));
        CHECK(g.set_real(g.c, &vr_g_rate_in, 1, &v));
        CHECK(g.do_step(g.c, t, next - t, 1));
        t = next;
    }
    if (maps) { /* the libraries this process has loaded, while both FMUs are */
        FILE *in = fopen("/proc/self/maps", "r"), *out = fopen(maps, "w");
        int ch;
        if (in && out)
            while ((ch = fgetc(in)) != EOF) fputc(ch, out);
        if (in) fclose(in);
        if (out) fclose(out);
    }
    CHECK(g.terminate(g.c));
    CHECK(l.terminate(l.c));
    g.free_(g.c);
    l.free_(l.c);
    dlclose(g.lib);
    dlclose(l.lib);
    return 0;
}
