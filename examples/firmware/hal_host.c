/* The board interface on the host: a motor with the reduced model's numbers of seca_params_default (18), an
 * end stop at the fully open position, the contact reaction r_0 theta_c, and an encoder with an unknown offset.
 * Runs 3 s: homing, slip-ready, then a 1000 N target from 1.5 s. hal_finish prints the outcome and fails unless
 * the plate homed and the force estimate is within 30 % of the target with the controller healthy. */
#include "hal.h"

#include <math.h>
#include <stdio.h>

#define SUBSTEPS 20
#define DURATION_S 3.0
#define FORCE_AT_S 1.5
#define TARGET_N 1000.0

static struct {
    double theta;  /* true motor angle from the open stop [rad] */
    double omega;  /* [rad/s] */
    double duty;
    long ticks;
    int homed_at;
} plant = {0.3 * 17.0, 0.0, 0.0, 0, -1};

int hal_running(void) { return (double)plant.ticks * (double)seca_params_default.T_s < DURATION_S; }

void hal_wait_for_tick(void)
{
    const seca_params_t *p = &seca_params_default;
    const double u = plant.duty * (double)p->V_max;
    const double h = (double)p->T_s / SUBSTEPS;
    for (int k = 0; k < SUBSTEPS; ++k) {
        const double contact = plant.theta > (double)p->theta_m_contact ? plant.theta - (double)p->theta_m_contact : 0.0;
        const double torque = (double)p->p_gain * u - (double)p->q_damping * plant.omega - (double)p->r_0 * contact;
        plant.omega += h * torque / (double)p->J_m_bar;
        plant.theta += h * plant.omega;
        if (plant.theta < 0.0) { /* the fully open stop */
            plant.theta = 0.0;
            plant.omega = plant.omega < 0.0 ? 0.0 : plant.omega;
        }
    }
    plant.ticks += 1;
}

long hal_encoder_counts(void)
{
    return 12345L + lround(plant.theta / (double)seca_params_default.encoder_resolution);
}

seca_real_t hal_force_target(void)
{
    return (double)plant.ticks * (double)seca_params_default.T_s >= FORCE_AT_S ? (seca_real_t)TARGET_N : 0;
}

void hal_set_duty(seca_real_t duty) { plant.duty = (double)duty; }

int hal_finish(const seca_app_t *app)
{
    const seca_params_t *p = &seca_params_default;
    const double mu_hat = (double)seca_ctrl_mu_hat(&app->ctrl);
    const double contact = plant.theta - (double)p->theta_m_contact;
    const double force = (double)seca_normal_force_gain(p, (seca_real_t)mu_hat) * (contact > 0.0 ? contact : 0.0);
    printf("SECA_VERSION %s, hardware sha256 %s\n", SECA_VERSION, SECA_HARDWARE_SHA256);
    printf("phase %d, health %d, reason %d, home count %ld, force %.0f N (target %.0f N)\n", (int)app->phase,
           (int)app->status.health, (int)app->status.reason, app->home_counts, force, TARGET_N);
    const int homed = app->home_counts == 12345L;
    return (homed && app->phase == SECA_APP_RUN && app->status.health != SECA_HEALTH_FAULT
            && fabs(force - TARGET_N) < 0.3 * TARGET_N) ? 0 : 1;
}
