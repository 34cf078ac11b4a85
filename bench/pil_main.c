/* PIL driver: the recorded sequence through seca_ctrl_step, results as bytes (bench/bench_step.py). */
#ifdef SECA_PIL_TIME
#define _POSIX_C_SOURCE 199309L
#include <time.h>
#endif
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "seca_controller.h"
#include "pil_inputs.h"

static seca_ctrl_t controller;

@COMMON@

int main(void) {
    int k, r;
    static seca_real_t u[SECA_PIL_SAMPLES];
    const seca_params_t *p = &seca_params_default;
#ifdef SECA_PIL_TIME
    const double start = seca_pil_now();
#endif
    for (r = 0; r < SECA_PIL_REPEAT; ++r) {
        seca_ctrl_init(&controller, p);
        for (k = 0; k < SECA_PIL_SAMPLES; ++k) {
            seca_ctrl_set_mode(&controller, (seca_mode_t)pil_mode[k]);
#ifdef SECA_PIL_COUNT
            seca_pil_begin();
#endif
            u[k] = seca_ctrl_step(&controller, p, pil_theta_m[k], pil_theta_md[k], pil_dtheta_md[k],
                                  pil_ddtheta_md[k]);
#ifdef SECA_PIL_COUNT
            seca_pil_end();
#endif
#ifndef SECA_PIL_QUIET
            print_bytes(u[k]);
            printf(" ");
            print_bytes(seca_ctrl_mu_hat(&controller));
            printf(" %u\n", (unsigned int)seca_ctrl_status(&controller));
#endif
        }
    }
#ifdef SECA_PIL_TIME
    printf("ns %.3f\n", (seca_pil_now() - start) / ((double)SECA_PIL_REPEAT * SECA_PIL_SAMPLES));
#endif
#ifdef SECA_PIL_QUIET
    print_bytes(u[SECA_PIL_SAMPLES - 1]);
    printf("\n");
#endif
    printf("end %d\n", SECA_PIL_SAMPLES);
    return 0;
}
