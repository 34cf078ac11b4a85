/* the recorded sequence through CasADi's step (bench/bench_step.py) */
#ifdef SECA_PIL_TIME
#define _POSIX_C_SOURCE 199309L
#include <time.h>
#endif
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "seca_controller.h"
#include "seca_casadi_step.h"
#include "pil_inputs.h"

@COMMON@

int main(void) {
    const seca_params_t *p = &seca_params_default;
    const casadi_real params[] = {@PARAMS@};
    seca_ctrl_t c;
    casadi_real s[2][@NS@], x[5], u, status, mu_hat;
    const casadi_real *arg[3];
    casadi_real *res[4];
    int k, r, which = 0;
#ifdef SECA_PIL_TIME
    const double start = seca_pil_now();
#endif
    seca_ctrl_init(&c, p);
    for (r = 0; r < SECA_PIL_REPEAT; ++r) {
        const casadi_real initial[@NS@] = {@STATE@};
        memcpy(s[which], initial, sizeof initial);
        for (k = 0; k < SECA_PIL_SAMPLES; ++k) {
            x[0] = pil_theta_m[k]; x[1] = pil_theta_md[k]; x[2] = pil_dtheta_md[k]; x[3] = pil_ddtheta_md[k];
            x[4] = (casadi_real)pil_mode[k];
            arg[0] = x; arg[1] = s[which]; arg[2] = params;
            res[0] = &u; res[1] = s[1 - which]; res[2] = &status; res[3] = &mu_hat;
#ifdef SECA_PIL_COUNT
            seca_pil_begin();
#endif
            seca_casadi_step(arg, res, 0, 0, 0);
#ifdef SECA_PIL_COUNT
            seca_pil_end();
#endif
#ifndef SECA_PIL_QUIET
            print_bytes(u);
            printf(" ");
            print_bytes(mu_hat);
            printf(" %u\n", (unsigned int)status);
#endif
            which = 1 - which;
        }
    }
#ifdef SECA_PIL_TIME
    printf("ns %.3f\n", (seca_pil_now() - start) / ((double)SECA_PIL_REPEAT * SECA_PIL_SAMPLES));
#endif
#ifdef SECA_PIL_QUIET
    print_bytes(u);
    printf("\n");
#endif
    printf("end %d\n", SECA_PIL_SAMPLES);
    return 0;
}
