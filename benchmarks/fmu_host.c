/* A native FMI 2.0 co-simulation master for one rbfnet FMU: what a simulator written in C does,
 * with no Python in the loop (benchmarks/bench_fmu.py builds and runs it).
 *
 *     fmu_host BINARY GUID N_MOTION P DT STEPS AMP_RAD FREQ_HZ
 *
 * loads the FMU's shared library, then, for k = 0 ... STEPS, sets the motion of a harmonic pitch
 * theta = AMP sin(2 pi f t) at t = k DT, reads the loads and calls fmi2DoStep(t, DT), as
 * examples/flight_loop.py does. It prints the wall time per step (us, the whole set/get/doStep
 * cycle, clock_gettime around the loop) and the loads at the last step (%.17g), so that the caller
 * checks the run against ROM.predict. Value references: the motion 0 ... N_MOTION - 1, the loads
 * N_MOTION ... N_MOTION + P - 1 (rbfnet.fmu's layout). */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

typedef void *fmi2Component;
typedef unsigned int fmi2ValueReference;
typedef int fmi2Status; /* fmi2OK = 0 */
typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, int);
    void *componentEnvironment;
} callbacks_t;

static void logger(void *env, const char *name, int status, const char *cat, const char *fmt, ...)
{
    va_list ap;
    (void)env;
    (void)cat;
    va_start(ap, fmt);
    fprintf(stderr, "[%s %d] ", name, status);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

typedef fmi2Component (*instantiate_t)(const char *, int, const char *, const char *, const callbacks_t *, int, int);
typedef fmi2Status (*setup_t)(fmi2Component, int, double, double, int, double);
typedef fmi2Status (*mode_t_)(fmi2Component);
typedef fmi2Status (*set_t)(fmi2Component, const fmi2ValueReference *, size_t, const double *);
typedef fmi2Status (*get_t)(fmi2Component, const fmi2ValueReference *, size_t, double *);
typedef fmi2Status (*step_t)(fmi2Component, double, double, int);
typedef void (*free_t)(fmi2Component);

/* the FMI function NAME of the FMU's library, as a pointer of type TYPE */
#define LOAD(type, name)                                                                                        \
    type name = (type)dlsym(lib, #name);                                                                        \
    if (!name) {                                                                                                \
        fprintf(stderr, "no %s in the FMU's binary\n", #name);                                                 \
        return 2;                                                                                               \
    }

int main(int argc, char **argv)
{
    if (argc != 9) {
        fprintf(stderr, "usage: %s BINARY GUID N_MOTION P DT STEPS AMP_RAD FREQ_HZ\n", argv[0]);
        return 2;
    }
    const int nm = atoi(argv[3]), p = atoi(argv[4]);
    const double dt = atof(argv[5]), amp = atof(argv[7]), f = atof(argv[8]);
    const long steps = atol(argv[6]);
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "%s\n", dlerror());
        return 2;
    }
    LOAD(instantiate_t, fmi2Instantiate)
    LOAD(setup_t, fmi2SetupExperiment)
    LOAD(mode_t_, fmi2EnterInitializationMode)
    LOAD(mode_t_, fmi2ExitInitializationMode)
    LOAD(set_t, fmi2SetReal)
    LOAD(get_t, fmi2GetReal)
    LOAD(step_t, fmi2DoStep)
    LOAD(free_t, fmi2FreeInstance)
    callbacks_t cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("host", 1 /* fmi2CoSimulation */, argv[2], "", &cb, 0, 0);
    if (!c) return 2;
    fmi2ValueReference in_vr[6], out_vr[8];
    double motion[6] = {0}, loads[8] = {0};
    for (int i = 0; i < nm; i++) in_vr[i] = (fmi2ValueReference)i;
    for (int q = 0; q < p; q++) out_vr[q] = (fmi2ValueReference)(nm + q);
    const double w = 2 * M_PI * f;
    fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0);
    fmi2EnterInitializationMode(c);
    motion[1] = amp * w; /* theta_dot at t = 0 */
    if (fmi2SetReal(c, in_vr, (size_t)nm, motion) || fmi2ExitInitializationMode(c)) return 1;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long k = 0; k <= steps; k++) {
        const double t = (double)k * dt;
        motion[0] = amp * sin(w * t);
        motion[1] = amp * w * cos(w * t);
        if (nm > 4) motion[4] = -amp * w * w * sin(w * t);
        if (fmi2SetReal(c, in_vr, (size_t)nm, motion) || fmi2GetReal(c, out_vr, (size_t)p, loads)) return 1;
        if (k < steps && fmi2DoStep(c, t, dt, 1)) return 1;
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    const double s = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    printf("%.6f", 1e6 * s / (double)(steps + 1));
    for (int q = 0; q < p; q++) printf(" %.17g", loads[q]);
    printf("\n");
    fmi2FreeInstance(c);
    dlclose(lib);
    return 0;
}
