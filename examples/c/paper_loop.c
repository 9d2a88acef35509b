/* The paper's experiment driven from C: the controller of the `paper` preset (or a TOML config over it,
 * given as the file argv[1]) through the C interface, and the caller's own plant, the cart-pole of eq. (2)
 * integrated by RK4 with the input held over each control period (the simulated plant of `nmp-ilc run
 * --preset paper`: one RK4 step per period, no disturbance, no friction).
 *
 * Prints one CSV row of metrics per completed iteration on stdout (`nmp-ilc run`'s iterations.csv
 * columns), and the stop reason on stderr. Exit 0 when learning ends by its budget or convergence, else the
 * status of the failure.
 *
 *   cc -O2 -ffp-contract=off -I crates/nmp-ilc-c/include examples/c/paper_loop.c \
 *      target/release/libnmp_ilc_c.a -lm -lpthread -ldl -o paper_loop
 *   ./paper_loop                 # synchronous updates
 *   ./paper_loop - realtime      # the update on a worker thread
 *
 * tests/c_examples.rs (crates/nmp-ilc-c) builds it and compares its rows with the frozen run to 1e-9. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "nmp_ilc.h"

/* The true plant of `paper`: m_c, m_p [kg], g [m/s^2], l [m]. */
static const double M_C = 1.378, M_P = 0.051, G = 9.81, L = 0.352;

/* Eq. (2): the cart-pole's vector field with the force u on the cart, in the order of the library's
 * `CartPoleParameters::vector_field`. */
static void vector_field(const double z[4], double u, double out[4]) {
    double s = sin(z[2]), c = cos(z[2]);
    double w2 = z[3] * z[3];
    double inv_m = 1.0 / (M_C + M_P * s * s);
    out[0] = z[1];
    out[1] = (-M_P * G * s * c + M_P * L * w2 * s + u) * inv_m;
    out[2] = z[3];
    out[3] = ((M_C + M_P) * G / L * s - M_P * w2 * s * c - u * c / L) * inv_m;
}

/* One RK4 step of length h with u held (the library's `rk4_step`). */
static void hold(double z[4], double u, double h) {
    double k1[4], k2[4], k3[4], k4[4], y[4];
    int i;
    vector_field(z, u, k1);
    for (i = 0; i < 4; i++) y[i] = z[i] + k1[i] * (0.5 * h);
    vector_field(y, u, k2);
    for (i = 0; i < 4; i++) y[i] = z[i] + k2[i] * (0.5 * h);
    vector_field(y, u, k3);
    for (i = 0; i < 4; i++) y[i] = z[i] + k3[i] * h;
    vector_field(y, u, k4);
    for (i = 0; i < 4; i++) z[i] = z[i] + (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * (h / 6.0);
}

/* Prints the message of the last failure (of `c`, or of this thread's creation for NULL). */
static int fail(const NmpIlcController *c, const char *what, NmpIlcStatus status) {
    char message[512];
    size_t needed = nmp_ilc_last_error(c, message, sizeof message);
    fprintf(stderr, "%s: %s (%s%s)\n", what, nmp_ilc_status_name((uint32_t)status), message,
            needed > sizeof message ? "..." : "");
    return (int)status;
}

/* Reads a whole file into a NUL-terminated string (NULL on failure). */
static char *read_file(const char *path) {
    FILE *f = fopen(path, "rb");
    char *text;
    long n;
    if (!f) return NULL;
    if (fseek(f, 0, SEEK_END) != 0 || (n = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
        fclose(f);
        return NULL;
    }
    text = malloc((size_t)n + 1);
    if (text && fread(text, 1, (size_t)n, f) != (size_t)n) {
        free(text);
        text = NULL;
    }
    if (text) text[n] = '\0';
    fclose(f);
    return text;
}

int main(int argc, char **argv) {
    NmpIlcOptions options = nmp_ilc_default_options();
    NmpIlcController *c = NULL;
    NmpIlcStatus status;
    NmpIlcStopReason reason;
    NmpIlcStatus outcome;
    double h, z[4] = {0.13, -0.13, -0.1, 0.2}, u = 0.0;
    size_t n, m, done = 0, iteration, i;
    bool learning = true;
    char name[64];

    if (nmp_ilc_abi_version() != NMP_ILC_ABI_VERSION) {
        fprintf(stderr, "the library's interface is version %u, this program's %u\n",
                (unsigned)nmp_ilc_abi_version(), (unsigned)NMP_ILC_ABI_VERSION);
        return 1;
    }
    options.real_time = argc > 2 && strcmp(argv[2], "realtime") == 0;
    if (argc > 1 && strcmp(argv[1], "-") != 0) {
        char *toml = read_file(argv[1]);
        if (!toml) {
            fprintf(stderr, "cannot read %s\n", argv[1]);
            return 2;
        }
        status = nmp_ilc_from_toml(toml, "paper", &options, &c);
        free(toml);
    } else {
        status = nmp_ilc_from_preset("paper", &options, &c);
    }
    if (status != NMP_ILC_STATUS_OK) return fail(NULL, "creating the controller", status);

    nmp_ilc_control_period(c, &h);
    nmp_ilc_state_dim(c, &n);
    nmp_ilc_input_dim(c, &m);
    if (n != 4 || m != 1) {
        fprintf(stderr, "this plant is the cart-pole: 4 states and 1 input, not %zu and %zu\n", n, m);
        nmp_ilc_free(c);
        return 2;
    }
    fprintf(stderr, "h = %g s, measurement:", h);
    for (i = 0; i < n; i++) {
        nmp_ilc_state_name(c, i, name, sizeof name, NULL);
        fprintf(stderr, " %s", name);
    }
    nmp_ilc_input_name(c, 0, name, sizeof name, NULL);
    fprintf(stderr, ", input: %s\n", name);

    printf("iteration,error_rms,redefined_error_rms,error_max,excursion_max,input_max,feedforward_rms,psi_rms,"
           "saturated_fraction\n");
    while (learning) {
        /* The caller's loop: measure, step, hold the input for one control period. */
        status = nmp_ilc_step(c, z, 4, &u, 1);
        if (status != NMP_ILC_STATUS_OK) {
            int code = fail(c, "step", status);
            nmp_ilc_free(c);
            return code;
        }
        hold(z, u, h);
        nmp_ilc_iteration(c, &iteration);
        if (iteration > done) {
            NmpIlcMetrics k;
            k.size = sizeof k;
            done = iteration;
            if ((status = nmp_ilc_last_metrics(c, &k)) != NMP_ILC_STATUS_OK) return fail(c, "metrics", status);
            printf("%llu,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", (unsigned long long)k.iteration,
                   k.error_rms, k.redefined_error_rms, k.error_max, k.excursion_max, k.input_max,
                   k.feedforward_rms, k.psi_rms, k.saturated_fraction);
        }
        nmp_ilc_is_learning(c, &learning);
    }
    nmp_ilc_stop_reason(c, &reason, &outcome);
    fprintf(stderr, "stop reason: %s after %zu iterations\n", nmp_ilc_stop_reason_name((uint32_t)reason), done);
    if (outcome != NMP_ILC_STATUS_OK) fail(c, "learning stopped", outcome);
    if ((status = nmp_ilc_free(c)) != NMP_ILC_STATUS_OK) return (int)status;
    return (int)outcome;
}
