/* eft_loop.c: a ground-motion record through the effective force testing loop, from C.
 *
 *     eft_loop [--best] [RECORD.csv]        (default: records/elcentro.csv)
 *
 * The record is a two-column CSV with a header, `time_s,accel_g` (or `accel_m/s2`), on a
 * uniform time grid. The loop is the library's default configuration (the paper's specimen
 * and 90 gpm valve, digital controller at 4096 Hz, one period of delay, linear correction):
 * what `eft run --single` runs without a configuration, over the same periods. `--best`
 * adds the model-based prediction and the look-ahead feedforward (the `best` variant of
 * `eft run`), which read the command over the window where each output acts. It prints
 * `key value` lines with every digit (%.17g) so a test can compare them with the Rust run.
 *
 * The simulation plays the specimen, actuator and valve here. Beside it, the controller
 * alone (`eft_controller_*`) is fed the simulation's measurements as a lab's ADC would
 * deliver them; its volts must equal the simulation's own controller's, which the last
 * line (`controller_max_volts_diff`) reports. In a lab, delete the simulation: the ADC
 * read and the DAC write marked below are the loop.
 *
 * Build (examples/c/README.md): cc -std=c11 -O2 -I crates/eft-capi/include
 *     examples/c/eft_loop.c target/release/libeft.a -lm -lpthread -ldl -o /tmp/eft_loop */

#include "eft.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Standard gravity (m/s^2): the `accel_g` column's unit, the same constant as eft-core's. */
#define STANDARD_GRAVITY 9.80665
/* Ground samples a step can be handed (the library needs at most 66: delay 64 + 2). */
#define MAX_GROUND 66
/* Largest record line. */
#define LINE 256

/* Read a `time,accel` CSV into SI samples; dt is t1 - t0. Returns 0 on success. */
static int read_record(const char *path, double **samples, size_t *len, double *dt) {
    FILE *f = fopen(path, "r");
    if (!f) {
        perror(path);
        return -1;
    }
    char line[LINE];
    if (!fgets(line, sizeof line, f)) {
        fprintf(stderr, "%s: empty\n", path);
        fclose(f);
        return -1;
    }
    double factor;
    if (strstr(line, "accel_g")) {
        factor = STANDARD_GRAVITY;
    } else if (strstr(line, "accel_m/s2")) {
        factor = 1.0;
    } else {
        fprintf(stderr, "%s: header must name accel_g or accel_m/s2\n", path);
        fclose(f);
        return -1;
    }
    size_t cap = 1024, n = 0;
    double *a = malloc(cap * sizeof *a);
    double t0 = 0.0, t1 = 0.0;
    while (a && fgets(line, sizeof line, f)) {
        char *end;
        double t = strtod(line, &end);
        if (end == line || *end != ',') {
            continue; /* a blank line */
        }
        double value = strtod(end + 1, NULL);
        if (n == cap) {
            double *grown = realloc(a, 2 * cap * sizeof *a);
            if (!grown) {
                free(a);
                a = NULL;
                break;
            }
            a = grown;
            cap *= 2;
        }
        if (n == 0) {
            t0 = t;
        } else if (n == 1) {
            t1 = t;
        }
        a[n++] = value * factor;
    }
    fclose(f);
    if (!a || n < 2) {
        fprintf(stderr, "%s: fewer than two samples\n", path);
        free(a);
        return -1;
    }
    *samples = a;
    *len = n;
    *dt = t1 - t0;
    return 0;
}

/* Print a failed call's status and what it names, then fail. */
static int fail(const char *call, EftStatus status, const EftError *error) {
    fprintf(stderr, "%s: %s", call, eft_status_name(status));
    if (error && error->field != 0) {
        fprintf(stderr, " (%s, index %u, value %.17g)", eft_field_name(error->field),
                error->index, error->value);
    }
    fprintf(stderr, "\n");
    return 1;
}

/* Memory for an object, obtained once at start: the library never allocates. */
static void *object_memory(size_t size, size_t align) {
    return aligned_alloc(align, (size + align - 1) / align * align);
}

/* 100 std(m - t) / std(t) over n samples, two passes: the lab's normalised error. */
static double normalised_error(const double *m, const double *t, size_t n) {
    double mean_t = 0.0, mean_e = 0.0;
    for (size_t i = 0; i < n; i++) {
        mean_t += t[i];
        mean_e += m[i] - t[i];
    }
    mean_t /= (double)n;
    mean_e /= (double)n;
    double var_t = 0.0, var_e = 0.0;
    for (size_t i = 0; i < n; i++) {
        double dt = t[i] - mean_t, de = (m[i] - t[i]) - mean_e;
        var_t += dt * dt;
        var_e += de * de;
    }
    return 100.0 * sqrt(var_e / (double)n) / sqrt(var_t / (double)n);
}

int main(int argc, char **argv) {
    int best = argc > 1 && strcmp(argv[1], "--best") == 0;
    const char *path = argc > 1 + best ? argv[1 + best] : "records/elcentro.csv";
    if (eft_abi_version() != EFT_ABI_VERSION) {
        fprintf(stderr, "libeft is ABI %u, eft.h is %u\n", eft_abi_version(), EFT_ABI_VERSION);
        return 1;
    }
    double *samples;
    size_t len;
    double dt;
    if (read_record(path, &samples, &len, &dt) != 0) {
        return 1;
    }
    EftRecord record = {samples, len, dt};

    /* ---- Start-up, not real-time: parameters, memory, validation. ---- */
    EftSimParams params;
    eft_sim_params_default(&params);
    if (best) {
        params.controller.prediction = EFT_PREDICTION_MODEL;
        params.controller.feedforward = 1;
    }
    EftError error;
    EftSim *sim;
    void *sim_mem = object_memory(eft_sim_size(), eft_sim_align());
    EftStatus status = eft_sim_init(sim_mem, eft_sim_size(), &params, &sim, &error);
    if (status != EFT_OK) {
        return fail("eft_sim_init", status, &error);
    }
    EftController *ctrl;
    void *ctrl_mem = object_memory(eft_controller_size(), eft_controller_align());
    status = eft_controller_init(ctrl_mem, eft_controller_size(), &params.controller, &ctrl,
                                 &error);
    if (status != EFT_OK) {
        return fail("eft_controller_init", status, &error);
    }
    EftSimInfo info;
    eft_sim_info(sim, &info);
    EftControllerInfo cinfo;
    eft_controller_info(ctrl, &cinfo);
    const double period = info.period, mass = params.command_mass;
    /* The periods `eft run` takes: floor(duration x rate) + 1. */
    const double duration = (double)(len - 1) * dt;
    const size_t steps = (size_t)floor(duration * params.controller.clock.rate_hz) + 1;
    const uint32_t n_ground = info.ground_samples;
    const size_t j1 = (size_t)lround(cinfo.window_s1 / period);
    const size_t j2 = (size_t)lround(cinfo.window_s2 / period);
    const uint32_t delay = params.controller.clock.delay_periods;
    /* Kept for the normalised error after the loop (the loop itself allocates nothing). */
    double *force = malloc(steps * sizeof *force);
    double *force_cmd = malloc(steps * sizeof *force_cmd);
    if (!force || !force_cmd || n_ground > MAX_GROUND || j2 >= MAX_GROUND) {
        fprintf(stderr, "out of memory or too long a window\n");
        return 1;
    }

    double ground[MAX_GROUND];
    double past_drive[MAX_GROUND] = {0}; /* the controller's drive volts, `delay` ago */
    double peak_force = 0, peak_x = 0, peak_v = 0, peak_spool = 0, peak_flow = 0;
    double max_diff = 0;
    size_t tracked = steps; /* samples before the interlock tripped */
    EftSample s = {0};
    /* ---- The real-time loop: one controller period per pass. In a lab, a fixed-period
     *      thread (SCHED_FIFO, clock_nanosleep to an absolute deadline) runs this body. ---- */
    for (size_t k = 0; k < steps; k++) {
        /* The command is known before the test: the record at t, t + T, ... */
        for (uint32_t j = 0; j < n_ground; j++) {
            eft_record_at(&record, (double)(k + j) * period, &ground[j]);
        }
        status = eft_sim_step(sim, ground, n_ground, &s);
        if (status < 0) {
            eft_sim_error(sim, &error);
            return fail("eft_sim_step", status, &error);
        }

        /* ---- Lab: the ADC read goes here (load cell N, LVDT m, velocity transducer m/s,
         *      accelerometer m/s^2); the simulation's sample stands in for it. ---- */
        EftControllerInput in = {0};
        in.force_cmd = -mass * ground[0];
        in.force_cmd_rate = -mass * (ground[1] - ground[0]) / period;
        in.force = s.force;
        in.displacement = s.displacement;
        in.velocity = s.velocity;
        in.acceleration = s.acceleration;
        in.window_force_cmd[0] = -mass * ground[j1];
        in.window_force_cmd[1] = -mass * ground[j2];
        EftControllerOutput out;
        status = eft_controller_update(ctrl, &in, &out);
        if (status != EFT_OK) {
            return fail("eft_controller_update", status, NULL);
        }
        /* ---- Lab: the DAC write goes here: out.drive_volts to the servovalve amplifier,
         *      `delay` periods after the ADC read (the computation delay). ---- */

        if (s.tripped) {
            /* The valves are being shut down: neither tracking nor the controller apply. */
            if (tracked == steps) {
                tracked = k;
            }
        } else {
            double held = k >= delay ? past_drive[(k - delay) % MAX_GROUND] : 0.0;
            double diffs[4] = {out.command_volts - s.command_volts,
                               out.correction_volts - s.correction_volts,
                               out.feedback_volts - s.feedback_volts, held - s.drive_volts};
            for (int i = 0; i < 4; i++) {
                max_diff = fmax(max_diff, fabs(diffs[i]));
            }
            peak_force = fmax(peak_force, fabs(s.force));
            peak_x = fmax(peak_x, fabs(s.displacement));
            peak_v = fmax(peak_v, fabs(s.velocity));
            peak_spool = fmax(peak_spool, fabs(s.spool));
            peak_flow = fmax(peak_flow, fabs(s.flow));
        }
        past_drive[k % MAX_GROUND] = out.drive_volts;
        force[k] = s.force;
        force_cmd[k] = s.force_cmd;
    }

    double peak_cmd = 0, peak_err = 0;
    for (size_t i = 0; i < tracked; i++) {
        peak_cmd = fmax(peak_cmd, fabs(force_cmd[i]));
        peak_err = fmax(peak_err, fabs(force[i] - force_cmd[i]));
    }
    printf("steps %zu\n", steps);
    printf("period_s %.17g\n", period);
    printf("peak_force_n %.17g\n", peak_force);
    printf("peak_displacement_m %.17g\n", peak_x);
    printf("peak_velocity_m_per_s %.17g\n", peak_v);
    printf("peak_spool %.17g\n", peak_spool);
    printf("peak_flow_m3_per_s %.17g\n", peak_flow);
    printf("force_normalised_error_pct %.17g\n", normalised_error(force, force_cmd, tracked));
    printf("force_peak_error_pct %.17g\n", 100.0 * peak_err / peak_cmd);
    printf("final_time_s %.17g\n", s.time);
    printf("final_force_n %.17g\n", s.force);
    printf("final_displacement_m %.17g\n", s.displacement);
    printf("final_velocity_m_per_s %.17g\n", s.velocity);
    printf("final_acceleration_m_per_s2 %.17g\n", s.acceleration);
    printf("final_pressure_pa %.17g\n", s.pressure);
    printf("final_drive_volts %.17g\n", s.drive_volts);
    printf("tripped %u\n", s.tripped);
    printf("controller_max_volts_diff %.17g\n", max_diff);
    free(force);
    free(force_cmd);
    free(ctrl_mem);
    free(sim_mem);
    free(samples);
    return 0;
}
