/* A worked example of the application layer around the generated controller (seca_app.h). */
#include "seca_app.h"

#include <math.h>

/* Homing: the opening voltage as a fraction of v_open, and the samples without a count change that mean the
 * plate rests on the fully open stop (four times the controller's own frozen-encoder window). */
#define SECA_APP_HOMING_FRACTION ((seca_real_t)0.5)
#define SECA_APP_HOMING_STILL(p) (4U * (p)->frozen_samples)
/* Without a force target the plate waits at this fraction of the free stroke (slip-ready). */
#define SECA_APP_READY_FRACTION ((seca_real_t)0.85)

void seca_app_init(seca_app_t *a, const seca_params_t *p, seca_real_t bandwidth)
{
    seca_ctrl_init(&a->ctrl, p);
    a->p = p;
    a->phase = SECA_APP_HOMING;
    a->home_counts = 0;
    a->last_counts = 0;
    a->still = 0U;
    a->safe_samples = 0U;
    a->bandwidth = bandwidth;
    a->theta_md = 0;
    a->dtheta_md = 0;
    a->ddtheta_md = 0;
    a->target = 0;
    a->status.status = SECA_STATUS_OK;
    a->status.health = SECA_HEALTH_OK;
    a->status.reason = SECA_REASON_NONE;
}

/* Volts -> PWM duty in [-1, 1]. */
static seca_real_t seca_app_duty(seca_real_t u, seca_real_t v_supply)
{
    const seca_real_t duty = u / v_supply;
    return duty > 1 ? 1 : (duty < -1 ? -1 : duty);
}

/* Drive open until the count has not changed for SECA_APP_HOMING_STILL samples: that count is theta_m = 0. The
 * reference then starts at the open stop, at rest. */
static seca_real_t seca_app_home(seca_app_t *a, long counts)
{
    const seca_params_t *p = a->p;
    a->still = (counts == a->last_counts) ? a->still + 1U : 0U;
    a->last_counts = counts;
    if (a->still < SECA_APP_HOMING_STILL(p)) {
        return -SECA_APP_HOMING_FRACTION * p->v_open;
    }
    a->home_counts = counts;
    a->theta_md = 0;
    a->dtheta_md = 0;
    a->ddtheta_md = 0;
    a->target = 0;
    seca_ctrl_clear_fault(&a->ctrl); /* a no-op after init; after a fault: the position is known again */
    seca_ctrl_set_mode(&a->ctrl, SECA_MODE_APPROACH);
    a->phase = SECA_APP_RUN;
    return 0;
}

/* The reference from the force target: the angle (16b) the target asks for at the current mu_hat, through a
 * critically damped second-order filter that gives the angle its speed and acceleration. */
static void seca_app_reference(seca_app_t *a, seca_real_t force_target)
{
    const seca_params_t *p = a->p;
    seca_real_t target = SECA_APP_READY_FRACTION * p->theta_m_contact;
    if (force_target > 0) {
        target = seca_motor_angle_for_force(p, seca_ctrl_mu_hat(&a->ctrl), force_target);
    }
    if (!isnan(target)) { /* NaN: a target outside the domain; keep the last one */
        a->target = target;
    }
    const seca_real_t wn = a->bandwidth;
    a->ddtheta_md = wn * wn * (a->target - a->theta_md) - 2 * wn * a->dtheta_md;
    a->theta_md += p->T_s * a->dtheta_md;
    a->dtheta_md += p->T_s * a->ddtheta_md;
}

/* The mode rules of the header: ENGAGE while a force is asked for; SLIP_READY once the reference is within the
 * last tenth of the way to the waiting position; APPROACH before. */
static void seca_app_mode(seca_app_t *a, seca_real_t force_target)
{
    const seca_real_t ready = SECA_APP_READY_FRACTION * a->p->theta_m_contact;
    if (force_target > 0) {
        seca_ctrl_set_mode(&a->ctrl, SECA_MODE_ENGAGE);
    } else if (a->theta_md >= (seca_real_t)0.9 * ready) {
        seca_ctrl_set_mode(&a->ctrl, SECA_MODE_SLIP_READY);
    } else {
        seca_ctrl_set_mode(&a->ctrl, SECA_MODE_APPROACH);
    }
}

seca_real_t seca_app_step(seca_app_t *a, long counts, seca_real_t force_target, seca_real_t v_supply)
{
    const seca_params_t *p = a->p;
    if (a->phase == SECA_APP_HOMING) {
        return seca_app_duty(seca_app_home(a, counts), v_supply);
    }
    /* counts -> rad from the fully open stop */
    const seca_real_t theta_m = (seca_real_t)(counts - a->home_counts) * p->encoder_resolution;
    seca_app_reference(a, force_target);
    seca_app_mode(a, force_target);
    const seca_real_t u = seca_ctrl_step_status(&a->ctrl, p, theta_m, a->theta_md, a->dtheta_md, a->ddtheta_md,
                                                &a->status);
    if (a->status.health == SECA_HEALTH_FAULT) {
        a->phase = SECA_APP_SAFE; /* report a->status.reason to the vehicle here */
    }
    if (a->phase == SECA_APP_SAFE) {
        a->safe_samples += 1U;
        if (a->safe_samples > p->open_samples) { /* the opening has run out: find the open stop again */
            a->safe_samples = 0U;
            a->still = 0U;
            a->phase = SECA_APP_HOMING;
        }
    }
    return seca_app_duty(u, v_supply);
}
