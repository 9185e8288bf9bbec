/* bench.c: the cost of one call through the C ABI, timed from C.
 *
 *     bench [STEPS]        (default 2000000)
 *
 * Times `eft_sim_init` once (start-up, cold), then `eft_sim_step` (one controller period
 * of the default SDOF loop) and
 * `eft_controller_update` (the controller alone) with clock_gettime(CLOCK_MONOTONIC) over
 * STEPS calls each, after a warm-up, and prints the mean ns per call. The ground motion is
 * a 1 Hz sine of 0.3 g computed before the timing, so the loop times the library alone.
 * Build as examples/c/README.md shows, against a release library. */

#define _POSIX_C_SOURCE 199309L
#include "eft.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

/* The ground motion repeats every PATTERN samples: 1 s at 4096 Hz, one sine period. */
#define PATTERN 4096
#define MAX_GROUND 66

static double now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

int main(int argc, char **argv) {
    long steps = argc > 1 ? atol(argv[1]) : 2000000;
    if (steps <= 0) {
        fprintf(stderr, "STEPS must be > 0\n");
        return 1;
    }
    EftSimParams params;
    eft_sim_params_default(&params);
    EftSim *sim;
    EftError error;
    size_t align = eft_sim_align();
    void *mem = aligned_alloc(align, (eft_sim_size() + align - 1) / align * align);
    double t_init = now_ns();
    if (eft_sim_init(mem, eft_sim_size(), &params, &sim, &error) != EFT_OK) {
        fprintf(stderr, "eft_sim_init: %s\n", eft_status_name(error.status));
        return 1;
    }
    double init_ns = now_ns() - t_init; /* once, cold: start-up, not the loop */
    EftSimInfo info;
    eft_sim_info(sim, &info);
    const double pi = 3.14159265358979323846;
    static double ag[PATTERN + MAX_GROUND];
    for (int k = 0; k < PATTERN + MAX_GROUND; k++) {
        ag[k] = 0.3 * 9.80665 * sin(2.0 * pi * (double)k / PATTERN);
    }
    EftSample s;
    double checksum = 0.0;
    for (long k = 0; k < steps / 10; k++) { /* warm-up: caches, branch predictors */
        eft_sim_step(sim, &ag[k % PATTERN], info.ground_samples, &s);
    }
    double t0 = now_ns();
    for (long k = 0; k < steps; k++) {
        if (eft_sim_step(sim, &ag[k % PATTERN], info.ground_samples, &s) < 0) {
            fprintf(stderr, "eft_sim_step failed at %ld\n", k);
            return 1;
        }
        checksum += s.force;
    }
    double sim_ns = (now_ns() - t0) / (double)steps;

    EftController *ctrl;
    void *cmem = aligned_alloc(eft_controller_align(), eft_controller_size());
    if (eft_controller_init(cmem, eft_controller_size(), &params.controller, &ctrl, &error) !=
        EFT_OK) {
        fprintf(stderr, "eft_controller_init: %s\n", eft_status_name(error.status));
        return 1;
    }
    EftControllerInput in = {0};
    EftControllerOutput out;
    t0 = now_ns();
    for (long k = 0; k < steps; k++) {
        in.force_cmd = -7940.0 * ag[k % PATTERN];
        in.force = 0.9 * in.force_cmd;
        in.velocity = 1e-3 * ag[(k + 1024) % PATTERN];
        eft_controller_update(ctrl, &in, &out);
        checksum += out.drive_volts;
    }
    double ctrl_ns = (now_ns() - t0) / (double)steps;

    printf("steps %ld\n", steps);
    printf("sim_init_ns %.0f\n", init_ns);
    printf("sim_step_ns %.3f\n", sim_ns);
    printf("controller_update_ns %.3f\n", ctrl_ns);
    /* Printed so the compiler cannot drop the calls' results. */
    printf("checksum %.6e\n", checksum);
    free(cmem);
    free(mem);
    return 0;
}
