/* Times the FMU's own C functions with no Python in between: dlopen the FMU binary, instantiate,
 * then N x (fmi2SetReal 7 inputs, fmi2DoStep, fmi2GetReal all outputs). Prints ns per call as
 * "comm_step_ns rk4_step_ns". Usage: plant_harness BINARY GUID N_STEPS COMM_STEP_S H_INTERNAL_S */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env; (void)name; (void)status; (void)category;
    fprintf(stderr, "%s\n", message);
}

static double now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

#define LOAD(name) fmi2##name##TYPE *name = (fmi2##name##TYPE *)dlsym(lib, "fmi2" #name)

int main(int argc, char **argv) {
    void *lib;
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c;
    fmi2ValueReference in_vr[7] = {0, 1, 2, 3, 4, 5, 6}, out_vr[26];
    fmi2Real in[7] = {3.4335, 3.4335, 3.4335, 3.4335, 0.0, 0.0, 0.0}, out[26];
    long i, n;
    double t0, comm, h;
    if (argc != 6) return 2;
    n = atol(argv[3]);
    comm = atof(argv[4]);
    h = atof(argv[5]);
    lib = dlopen(argv[1], RTLD_NOW);
    if (lib == NULL) return 3;
    {
        LOAD(Instantiate); LOAD(SetupExperiment); LOAD(EnterInitializationMode);
        LOAD(ExitInitializationMode); LOAD(SetReal); LOAD(GetReal); LOAD(DoStep); LOAD(FreeInstance);
        for (i = 0; i < 26; i++) out_vr[i] = (fmi2ValueReference)(29 + i);
        c = Instantiate("bench", fmi2CoSimulation, argv[2], "", &callbacks, fmi2False, fmi2False);
        if (c == NULL) return 4;
        SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
        EnterInitializationMode(c);
        ExitInitializationMode(c);
        t0 = now_ns();
        for (i = 0; i < n; i++) {
            if (SetReal(c, in_vr, 7, in) || DoStep(c, (double)i * comm, comm, fmi2True) || GetReal(c, out_vr, 26, out))
                return 5;
        }
        printf("%.3f %.3f\n", (now_ns() - t0) / (double)n, (now_ns() - t0) / (double)n / (comm / h + 0.0));
        FreeInstance(c);
    }
    return 0;
}
