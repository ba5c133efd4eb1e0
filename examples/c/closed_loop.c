/*
 * closed_loop.c - a 4 kHz control loop through the schoenflies C API.
 *
 * The controller (sf_controller_step) drives the core's simulated plant (sf_plant_*): the
 * same loop as schoenflies.simulate in Python, so the torques agree with it (to 1e-12 N m,
 * checked by tests/test_c_abi.py). On a real machine, replace sf_plant_state with the
 * encoder/tachometer read and sf_plant_step with the drive command; the rest stays.
 *
 * Usage:
 *   closed_loop ROBOT.toml SPEC REFERENCE.txt OUT.txt [--realtime]
 *
 *   ROBOT.toml     robot file (python/schoenflies/data/prototype.toml, docs/parameters.md)
 *   SPEC           controller spec file, TOML or JSON, e.g.
 *                    law = "computed_torque"
 *                    kp = 955.0
 *                    kd = 1000.0
 *                    lam = 0.5
 *   REFERENCE.txt  the Cartesian reference sampled on the control grid (written by Python:
 *                  sf.pick_and_place_cycle(cpm=120).to_control_table("REFERENCE.txt")): a first line
 *                  "t0 period n" [s, s, -], then n lines of 12 numbers: pose (x, y, z [m],
 *                  phi [rad]), pose_dot [m/s, rad/s], pose_ddot [m/s^2, rad/s^2]
 *   OUT.txt        written: n lines "t tau_1 tau_2 tau_3 tau_4" [s, N m]
 *   --realtime     pace the loop on CLOCK_MONOTONIC at the period (absolute deadlines,
 *                  clock_nanosleep), lock memory and ask for SCHED_FIFO where permitted;
 *                  without it the loop runs as fast as it can.
 *
 * Build (static library; see docs/realtime.md for pkg-config and CMake):
 *   cargo build -p schoenflies-c --release
 *   cc -std=c11 -O2 -Iinclude examples/c/closed_loop.c target/release/libschoenflies_c.a \
 *      -lpthread -ldl -lm -o closed_loop
 */
#define _GNU_SOURCE
#include <errno.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>

#include "schoenflies.h"

/* Report the failing call with the library's message and leave. */
#define CHECK(call)                                                                        \
    do {                                                                                   \
        SfStatus st_ = (call);                                                             \
        if (st_ != SF_OK) {                                                                \
            fprintf(stderr, "closed_loop: %s failed: %s (%s)\n", #call, sf_last_error(),   \
                    sf_status_str(st_));                                                   \
            exit(1);                                                                       \
        }                                                                                  \
    } while (0)

/* The whole file as a NUL-terminated string (configuration time: allocation is fine). */
static char *read_text(const char *path) {
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "closed_loop: cannot open %s: %s\n", path, strerror(errno));
        exit(1);
    }
    if (fseek(f, 0, SEEK_END) != 0) {
        fprintf(stderr, "closed_loop: cannot seek %s\n", path);
        exit(1);
    }
    long n = ftell(f);
    rewind(f);
    char *s = malloc((size_t)n + 1);
    if (!s || fread(s, 1, (size_t)n, f) != (size_t)n) {
        fprintf(stderr, "closed_loop: cannot read %s\n", path);
        exit(1);
    }
    s[n] = '\0';
    fclose(f);
    return s;
}

typedef struct {
    double pose[4], pose_dot[4], pose_ddot[4];
} Sample;

static Sample *read_reference(const char *path, double *t0, double *period, long *n) {
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, "closed_loop: cannot open %s: %s\n", path, strerror(errno));
        exit(1);
    }
    if (fscanf(f, "%lf %lf %ld", t0, period, n) != 3 || *n < 2 || !(*period > 0.0)) {
        fprintf(stderr, "closed_loop: %s: first line must be \"t0 period n\" (n >= 2)\n", path);
        exit(1);
    }
    Sample *r = malloc((size_t)*n * sizeof *r);
    if (!r) {
        fprintf(stderr, "closed_loop: out of memory for %ld samples\n", *n);
        exit(1);
    }
    for (long k = 0; k < *n; k++) {
        double *v[3] = {r[k].pose, r[k].pose_dot, r[k].pose_ddot};
        for (int a = 0; a < 3; a++)
            for (int i = 0; i < 4; i++)
                if (fscanf(f, "%lf", &v[a][i]) != 1) {
                    fprintf(stderr, "closed_loop: %s: sample %ld: expected 12 numbers\n", path, k);
                    exit(1);
                }
    }
    fclose(f);
    return r;
}

static double seconds(const struct timespec *a, const struct timespec *b) {
    return (double)(b->tv_sec - a->tv_sec) + 1e-9 * (double)(b->tv_nsec - a->tv_nsec);
}

static void add_ns(struct timespec *t, long ns) {
    t->tv_nsec += ns;
    while (t->tv_nsec >= 1000000000L) {
        t->tv_nsec -= 1000000000L;
        t->tv_sec += 1;
    }
}

int main(int argc, char **argv) {
    if (argc < 5 || argc > 6 || (argc == 6 && strcmp(argv[5], "--realtime") != 0)) {
        fprintf(stderr, "usage: %s ROBOT.toml SPEC REFERENCE.txt OUT.txt [--realtime]\n", argv[0]);
        return 2;
    }
    int realtime = argc == 6;

    /* ---- configuration (allocates, parses; not real-time) ---- */
    char *robot_text = read_text(argv[1]);
    char *spec = read_text(argv[2]);
    double t0, period;
    long n;
    Sample *ref = read_reference(argv[3], &t0, &period, &n);
    double (*tau_log)[4] = malloc((size_t)n * sizeof *tau_log);
    if (!tau_log) {
        fprintf(stderr, "closed_loop: out of memory\n");
        return 1;
    }

    SfRobot *robot = NULL;
    SfController *ctl = NULL;
    SfPlant *plant = NULL;
    CHECK(sf_robot_from_toml(robot_text, &robot));
    CHECK(sf_controller_new(robot, spec, &ctl));
    CHECK(sf_controller_check_robot(ctl, robot));
    /* The plant of schoenflies.simulate's defaults: rigid model, the robot's friction, one
     * RK4 step per period, starting on the reference. */
    CHECK(sf_plant_new(robot, "model = \"rigid\"\nfriction = \"params\"\nsubsteps = 1",
                       ref[0].pose, ref[0].pose_dot, &plant));

    if (realtime) {
        if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
            fprintf(stderr, "closed_loop: mlockall: %s (continuing unlocked)\n", strerror(errno));
        struct sched_param sp = {.sched_priority = 80};
        if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
            fprintf(stderr, "closed_loop: SCHED_FIFO: %s (continuing at normal priority)\n",
                    strerror(errno));
    }

    /* ---- the real-time loop: no allocation, no I/O ---- */
    long period_ns = (long)(period * 1e9 + 0.5);
    struct timespec next, before, after;
    clock_gettime(CLOCK_MONOTONIC, &next);
    double worst = 0.0, total = 0.0;
    long overruns = 0;
    double pose[4], pose_dot[4], theta[4], theta_dot[4];
    for (long k = 0; k < n; k++) {
        double t = t0 + (double)k * period;
        /* read: the measured joint state (encoders, tachometers) */
        CHECK(sf_plant_state(plant, pose, pose_dot, theta, theta_dot));
        /* update: one control step */
        clock_gettime(CLOCK_MONOTONIC, &before);
        CHECK(sf_controller_step(ctl, t, theta, theta_dot, ref[k].pose, ref[k].pose_dot,
                                 ref[k].pose_ddot, tau_log[k]));
        clock_gettime(CLOCK_MONOTONIC, &after);
        double dt = seconds(&before, &after);
        total += dt;
        if (dt > worst)
            worst = dt;
        /* write: the torque command, held over the period (the plant integrates it) */
        if (k + 1 < n)
            CHECK(sf_plant_step(plant, tau_log[k], period));
        if (realtime) {
            add_ns(&next, period_ns);
            struct timespec now;
            clock_gettime(CLOCK_MONOTONIC, &now);
            if (seconds(&next, &now) > 0.0)
                overruns++;
            while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL) == EINTR) {
            }
        }
    }

    /* ---- after the loop ---- */
    uint64_t sat[4];
    CHECK(sf_controller_saturation_counts(ctl, sat));
    FILE *out = fopen(argv[4], "w");
    if (!out) {
        fprintf(stderr, "closed_loop: cannot write %s: %s\n", argv[4], strerror(errno));
        return 1;
    }
    for (long k = 0; k < n; k++)
        fprintf(out, "%.17g %.17g %.17g %.17g %.17g\n", t0 + (double)k * period, tau_log[k][0],
                tau_log[k][1], tau_log[k][2], tau_log[k][3]);
    fclose(out);
    printf("schoenflies %s: %ld steps at %.0f Hz (%s)\n", sf_version(), n, 1.0 / period,
           realtime ? "paced" : "as fast as possible");
    printf("sf_controller_step: mean %.2f us, max %.2f us\n", 1e6 * total / (double)n, 1e6 * worst);
    if (realtime)
        printf("deadline overruns: %ld\n", overruns);
    printf("saturated steps per joint: %llu %llu %llu %llu\n", (unsigned long long)sat[0],
           (unsigned long long)sat[1], (unsigned long long)sat[2], (unsigned long long)sat[3]);
    printf("final pose: x %.3f mm, y %.3f mm, z %.3f mm, phi %.3f deg\n", 1e3 * pose[0],
           1e3 * pose[1], 1e3 * pose[2], pose[3] * 57.29577951308232);

    sf_plant_free(plant);
    sf_controller_free(ctl);
    sf_robot_free(robot);
    free(tau_log);
    free(ref);
    free(spec);
    free(robot_text);
    return 0;
}
