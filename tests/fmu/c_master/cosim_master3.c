/* A plain C FMI 3.0 co-simulation master (no Python anywhere): the FMI 3.0 gouge
 * FMU on the FMI 3.0 spring-block loader FMU, with the coupling of cosim_master.c
 * (each step the loader gets the gouge's stress at t and steps, then the gouge
 * gets the loader's strain rate for the same step and steps).
 *
 * usage: cosim_master3 GOUGE_SO GOUGE_RESOURCES GOUGE_TOKEN LOADER_SO LOADER_RESOURCES LOADER_TOKEN DT
 *            N_STEPS G_STRESS_VR G_RATE_IN_VR L_STRESS_IN_VR L_RATE_VR [SET ...] [OUT ...]
 *   SET: gR:VR=VALUE, gI:VR=VALUE, gS:VR=TEXT (gouge), lR:VR=VALUE (loader)
 *   OUT: og:VR or ol:VR, a Float64 column printed after the time, in order;
 *        ag:VR:N, the N values of the gouge's Float64 array VR, as N columns
 * prints one CSV line per communication point.  With MAPS_OUT set, the
 * process's memory map is copied there after the run (the loaded libraries);
 * with CYCLES=n, both FMUs are first instantiated and freed n times.
 * Exit status: 0 on success, 2 on a usage error, 3 when an FMU refuses a call.
 */
#include <dlfcn.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi3Instance;
typedef void *fmi3InstanceEnvironment;
typedef uint32_t fmi3ValueReference;
typedef double fmi3Float64;
typedef int32_t fmi3Int32;
typedef bool fmi3Boolean;
typedef const char *fmi3String;
typedef enum { fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal } fmi3Status;
typedef void (*fmi3LogMessageCallback)(fmi3InstanceEnvironment, fmi3Status, fmi3String, fmi3String);
typedef void (*fmi3IntermediateUpdateCallback)(fmi3InstanceEnvironment, fmi3Float64, fmi3Boolean, fmi3Boolean,
                                               fmi3Boolean, fmi3Boolean, fmi3Boolean *, fmi3Float64 *);

typedef struct {
    void *lib;
    fmi3Instance (*instantiate)(fmi3String, fmi3String, fmi3String, fmi3Boolean, fmi3Boolean, fmi3Boolean,
                                fmi3Boolean, const fmi3ValueReference *, size_t, fmi3InstanceEnvironment,
                                fmi3LogMessageCallback, fmi3IntermediateUpdateCallback);
    fmi3Status (*enter)(fmi3Instance, fmi3Boolean, fmi3Float64, fmi3Float64, fmi3Boolean, fmi3Float64);
    fmi3Status (*exit_)(fmi3Instance);
    fmi3Status (*terminate)(fmi3Instance);
    void (*free_)(fmi3Instance);
    fmi3Status (*set_float64)(fmi3Instance, const fmi3ValueReference *, size_t, const fmi3Float64 *, size_t);
    fmi3Status (*get_float64)(fmi3Instance, const fmi3ValueReference *, size_t, fmi3Float64 *, size_t);
    fmi3Status (*set_int32)(fmi3Instance, const fmi3ValueReference *, size_t, const fmi3Int32 *, size_t);
    fmi3Status (*set_string)(fmi3Instance, const fmi3ValueReference *, size_t, const fmi3String *, size_t);
    fmi3Status (*do_step)(fmi3Instance, fmi3Float64, fmi3Float64, fmi3Boolean, fmi3Boolean *, fmi3Boolean *,
                          fmi3Boolean *, fmi3Float64 *);
    fmi3Instance c;
} fmu;

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    fprintf(stderr, "%s status %d: %s\n", category ? category : "", (int)status, message ? message : "");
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
    *(void **)&f->instantiate = sym(f->lib, "fmi3InstantiateCoSimulation");
    *(void **)&f->enter = sym(f->lib, "fmi3EnterInitializationMode");
    *(void **)&f->exit_ = sym(f->lib, "fmi3ExitInitializationMode");
    *(void **)&f->terminate = sym(f->lib, "fmi3Terminate");
    *(void **)&f->free_ = sym(f->lib, "fmi3FreeInstance");
    *(void **)&f->set_float64 = sym(f->lib, "fmi3SetFloat64");
    *(void **)&f->get_float64 = sym(f->lib, "fmi3GetFloat64");
    *(void **)&f->set_int32 = sym(f->lib, "fmi3SetInt32");
    *(void **)&f->set_string = sym(f->lib, "fmi3SetString");
    *(void **)&f->do_step = sym(f->lib, "fmi3DoStep");
}

static fmi3Instance instantiate(fmu *f, const char *name, const char *token, const char *resources) {
    return f->instantiate(name, token, resources, false, true, false, false, NULL, 0, NULL, logger, NULL);
}

static fmi3Status step(fmu *f, double t, double h) {
    fmi3Boolean event = false, stop = false, early = false;
    fmi3Float64 last = 0.0;
    return f->do_step(f->c, t, h, true, &event, &stop, &early, &last);
}

#define CHECK(call)                                                  \
    do {                                                             \
        fmi3Status s_ = (call);                                      \
        if (s_ != fmi3OK) {                                          \
            fprintf(stderr, "%s returned status %d\n", #call, s_);   \
            return 3;                                                \
        }                                                            \
    } while (0)

int main(int argc, char **argv) {
    fmu g, l;
    int i, k, n_steps, n_out = 0, cycles;
    double dt, t = 0.0;
    fmi3ValueReference vr_g_stress, vr_g_rate_in, vr_l_stress_in, vr_l_rate;
    char out_which[64];
    fmi3ValueReference out_vr[64];
    size_t out_n[64];
    double *values = NULL;
    size_t most = 1;
    const char *maps = getenv("MAPS_OUT"), *cyc = getenv("CYCLES");
    if (argc < 13) {
        fprintf(stderr, "usage: %s GOUGE_SO GOUGE_RESOURCES GOUGE_TOKEN LOADER_SO LOADER_RESOURCES LOADER_TOKEN "
                        "DT N_STEPS G_STRESS_VR G_RATE_IN_VR L_STRESS_IN_VR L_RATE_VR [SET...] [OUT...]\n", argv[0]);
        return 2;
    }
    load(&g, argv[1]);
    load(&l, argv[4]);
    dt = atof(argv[7]);
    n_steps = atoi(argv[8]);
    vr_g_stress = (fmi3ValueReference)strtoul(argv[9], NULL, 10);
    vr_g_rate_in = (fmi3ValueReference)strtoul(argv[10], NULL, 10);
    vr_l_stress_in = (fmi3ValueReference)strtoul(argv[11], NULL, 10);
    vr_l_rate = (fmi3ValueReference)strtoul(argv[12], NULL, 10);
    cycles = cyc ? atoi(cyc) : 0;
    for (i = 0; i < cycles; i++) { /* instantiate and free, for the leak check */
        g.c = instantiate(&g, "cycle", argv[3], argv[2]);
        l.c = instantiate(&l, "cycle", argv[6], argv[5]);
        if (!g.c || !l.c) return 3;
        g.free_(g.c);
        l.free_(l.c);
    }
    g.c = instantiate(&g, "gouge", argv[3], argv[2]);
    l.c = instantiate(&l, "loader", argv[6], argv[5]);
    if (!g.c || !l.c) {
        fprintf(stderr, "fmi3InstantiateCoSimulation failed\n");
        return 3;
    }
    for (i = 13; i < argc; i++) {
        const char *a = argv[i];
        fmu *f = a[0] == 'g' ? &g : &l;
        unsigned vr;
        char *eq = strchr(a, '=');
        if ((a[0] == 'o' || a[0] == 'a') && n_out < 64 && strlen(a) > 3) {
            char *rest;
            out_which[n_out] = a[0] == 'a' ? 'a' : a[1];
            out_vr[n_out] = (fmi3ValueReference)strtoul(a + 3, &rest, 10);
            out_n[n_out] = a[0] == 'a' && *rest == ':' ? (size_t)strtoul(rest + 1, NULL, 10) : 1;
            if (out_n[n_out] > most) most = out_n[n_out];
            n_out++;
            continue;
        }
        if (!eq || strlen(a) < 4 || a[2] != ':') {
            fprintf(stderr, "bad argument %s\n", a);
            return 2;
        }
        vr = (unsigned)strtoul(a + 3, NULL, 10);
        if (a[1] == 'R') {
            double v = atof(eq + 1);
            CHECK(f->set_float64(f->c, &vr, 1, &v, 1));
        } else if (a[1] == 'I') {
            fmi3Int32 v = atoi(eq + 1);
            CHECK(f->set_int32(f->c, &vr, 1, &v, 1));
        } else {
            const char *v = eq + 1;
            CHECK(f->set_string(f->c, &vr, 1, &v, 1));
        }
    }
    values = malloc(sizeof *values * most);
    if (!values) return 3;
    CHECK(g.enter(g.c, false, 0.0, 0.0, false, 0.0));
    CHECK(g.exit_(g.c));
    CHECK(l.enter(l.c, false, 0.0, 0.0, false, 0.0));
    CHECK(l.exit_(l.c));
    for (k = 0; k <= n_steps; k++) {
        double v, next;
        size_t j;
        printf("%.17g", t);
        for (i = 0; i < n_out; i++) {
            fmu *f = out_which[i] == 'l' ? &l : &g;
            CHECK(f->get_float64(f->c, &out_vr[i], 1, values, out_n[i]));
            for (j = 0; j < out_n[i]; j++) printf(",%.17g", values[j]);
        }
        printf("\n");
        if (k == n_steps) break;
        next = (k + 1) * dt;
        CHECK(g.get_float64(g.c, &vr_g_stress, 1, &v, 1));
        CHECK(l.set_float64(l.c, &vr_l_stress_in, 1, &v, 1));
        CHECK(step(&l, t, next - t));
        CHECK(l.get_float64(l.c, &vr_l_rate, 1, &v, 1));
        CHECK(g.set_float64(g.c, &vr_g_rate_in, 1, &v, 1));
        CHECK(step(&g, t, next - t));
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
    free(values);
    CHECK(g.terminate(g.c));
    CHECK(l.terminate(l.c));
    g.free_(g.c);
    l.free_(l.c);
    dlclose(g.lib);
    dlclose(l.lib);
    return 0;
}
