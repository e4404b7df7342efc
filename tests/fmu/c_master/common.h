/* What the test masters share: loading an FMU's library and looking up its
 * functions, refusing on the first status that is not OK, and copying the
 * process's memory map. */
#ifndef STZ_TEST_MASTER_COMMON_H
#define STZ_TEST_MASTER_COMMON_H

#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>

/* The function `name` of the loaded library `lib`; exit status 3 if it is missing. */
static inline void *sym(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "missing symbol %s\n", name);
        exit(3);
    }
    return f;
}

/* dlopen `path`; exit status 3 if it cannot be loaded. */
static inline void *open_library(const char *path) {
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        exit(3);
    }
    return lib;
}

/* Return 3 from the calling function unless `call` returns OK (0 in FMI 2.0 and 3.0). */
#define CHECK(call)                                                  \
    do {                                                             \
        int s_ = (int)(call);                                        \
        if (s_ != 0) {                                               \
            fprintf(stderr, "%s returned status %d\n", #call, s_);   \
            return 3;                                                \
        }                                                            \
    } while (0)

/* Copy /proc/self/maps (the libraries this process has loaded) to `path`. */
static inline void dump_maps(const char *path) {
    FILE *in = fopen("/proc/self/maps", "r"), *out = fopen(path, "w");
    int ch;
    if (in && out)
        while ((ch = fgetc(in)) != EOF) fputc(ch, out);
    if (in) fclose(in);
    if (out) fclose(out);
}

#endif
