/* The benchmark's closed loop written by hand in C: the reference that `mrcontrol bench` measures
 * the evaluator against (benchmarks/closedloop_speed.py compiles and runs it side by side).
 *
 * The quarter car of seed 002 (Sosthene et al. 2018, Table 2) with the Shen (2005) modified
 * Bouc-Wen damper in place of its passive damper, on/off skyhook (highest current when
 * v_s (v_s - v_u) > 0) sampled every DT with the current held, RK4 with SUBSTEPS sub-steps and
 * the road interpolated linearly between samples: the arithmetic of mrcontrol.closedloop, with
 * the parameters as compile-time constants (-D...), which only helps the C.
 *
 * Usage: quarter_car_reference ROAD.bin SAMPLES REPEATS
 *   ROAD.bin: SAMPLES doubles of road displacement, then SAMPLES of road velocity.
 * Prints: the median wall time of one run in ms, and the rms body acceleration. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static void rates(const double *x, double current, double road, double road_velocity, double *dx,
                  double *acceleration) {
    double stroke = x[0] - x[1], velocity = x[2] - x[3], y = x[4], h = x[5];
    double c1 = C1A + C1B * current, c0 = C0A + C0B * current, alpha = ALPHA_A + ALPHA_B * current;
    double y_rate = (alpha * h + c0 * velocity + K0 * (stroke - y)) / (c0 + c1);
    double relative = velocity - y_rate, magnitude = fabs(h);
    double h_rate = -GAMMA * fabs(relative) * h * pow(magnitude, N_EXP - 1.0)
                    - BETA * relative * pow(magnitude, N_EXP) + A_BW * relative;
    double force = c1 * y_rate + K1 * stroke; /* the static force k1 (0 - x0) is in the equilibrium */
    double spring = KS * stroke, tyre = KT * (x[1] - road) + CT * (x[3] - road_velocity);
    dx[0] = x[2];
    dx[1] = x[3];
    dx[2] = (-spring - force) / MS;
    dx[3] = (spring + force - tyre) / MU;
    dx[4] = y_rate;
    dx[5] = h_rate;
    *acceleration = dx[2];
}

static double run(const double *road, const double *road_velocity, long samples, double *record) {
    double x[6] = {0, 0, 0, 0, 0, 0}, current = 0.0, h = DT / SUBSTEPS, sum = 0.0;
    for (long k = 0; k + 1 < samples; ++k) {
        current = x[2] * (x[2] - x[3]) > 0 ? CURRENT_MAX : 0.0;
        double dx[6], a;
        rates(x, current, road[k], road_velocity[k], dx, &a);
        record[k] = a;
        sum += a * a;
        for (int s = 0; s < SUBSTEPS; ++s) {
            double k1[6], k2[6], k3[6], k4[6], t[6], unused;
            double f0 = (double)s / SUBSTEPS, fh = (s + 0.5) / SUBSTEPS, f1 = (s + 1.0) / SUBSTEPS;
            double z0 = road[k] + (road[k + 1] - road[k]) * f0, v0 = road_velocity[k] + (road_velocity[k + 1] - road_velocity[k]) * f0;
            double zh = road[k] + (road[k + 1] - road[k]) * fh, vh = road_velocity[k] + (road_velocity[k + 1] - road_velocity[k]) * fh;
            double z1 = road[k] + (road[k + 1] - road[k]) * f1, v1 = road_velocity[k] + (road_velocity[k + 1] - road_velocity[k]) * f1;
            rates(x, current, z0, v0, k1, &unused);
            for (int i = 0; i < 6; ++i) t[i] = x[i] + h / 2 * k1[i];
            rates(t, current, zh, vh, k2, &unused);
            for (int i = 0; i < 6; ++i) t[i] = x[i] + h / 2 * k2[i];
            rates(t, current, zh, vh, k3, &unused);
            for (int i = 0; i < 6; ++i) t[i] = x[i] + h * k3[i];
            rates(t, current, z1, v1, k4, &unused);
            for (int i = 0; i < 6; ++i) x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
        }
    }
    return sqrt(sum / (samples - 1));
}

static int compare(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv) {
    if (argc != 4) return 2;
    long samples = atol(argv[2]);
    int repeats = atoi(argv[3]);
    double *road = malloc(2 * samples * sizeof(double)), *record = malloc(samples * sizeof(double));
    double *times = malloc(repeats * sizeof(double)), rms = 0.0;
    FILE *file = fopen(argv[1], "rb");
    if (!file || fread(road, sizeof(double), 2 * samples, file) != (size_t)(2 * samples)) return 2;
    fclose(file);
    for (int r = 0; r < repeats; ++r) {
        struct timespec start, stop;
        clock_gettime(CLOCK_MONOTONIC, &start);
        rms = run(road, road + samples, samples, record);
        clock_gettime(CLOCK_MONOTONIC, &stop);
        times[r] = (stop.tv_sec - start.tv_sec) * 1e3 + (stop.tv_nsec - start.tv_nsec) * 1e-6;
    }
    qsort(times, repeats, sizeof(double), compare);
    printf("%.6f %.12g\n", times[repeats / 2], rms);
    return 0;
}
