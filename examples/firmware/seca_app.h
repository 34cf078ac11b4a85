/**
 * @file seca_app.h
 * @brief A worked example of the application layer around the generated controller: encoder counts -> rad,
 *        homing to the fully open stop, the reference and its derivatives from a force target, the mode rules,
 *        volts -> PWM duty, and the reaction to a fault. Not generated: copy and adapt it.
 *
 * One seca_app_t per actuator; seca_app_step() once per sample T_s (p->T_s) from one context (a timer ISR or
 * one task). No heap, no globals.
 */
#ifndef SECA_APP_H
#define SECA_APP_H

#include "seca_controller.h"

/** What the application is doing. */
typedef enum {
    SECA_APP_HOMING = 0, /**< driving open until the count stops: the fully open stop defines theta_m = 0 */
    SECA_APP_RUN = 1,    /**< the controller runs on the force target */
    SECA_APP_SAFE = 2    /**< the controller's safe state; the application re-homes once it has run out */
} seca_app_phase_t;

typedef struct {
    seca_ctrl_t ctrl;
    const seca_params_t *p;
    seca_app_phase_t phase;
    long home_counts;         /**< encoder count at the fully open stop */
    long last_counts;
    unsigned int still;       /**< homing: consecutive samples without a count change */
    unsigned int safe_samples; /**< samples spent in SECA_APP_SAFE */
    seca_real_t bandwidth;    /**< natural frequency of the reference filter [rad/s] */
    seca_real_t theta_md;     /**< reference angle [rad], from the fully open stop */
    seca_real_t dtheta_md;    /**< its derivative [rad/s] */
    seca_real_t ddtheta_md;   /**< its second derivative [rad/s^2] */
    seca_real_t target;       /**< the angle the force target asks for [rad] */
    seca_step_status_t status; /**< the controller's report of the last step */
} seca_app_t;

/** Start homing. bandwidth: the reference filter's natural frequency [rad/s] (30 rad/s in the simulator). */
void seca_app_init(seca_app_t *a, const seca_params_t *p, seca_real_t bandwidth);

/**
 * @brief One sample: the encoder count and the force target in, the PWM duty out.
 * @param counts encoder counter (signed, counts grow when the clutch closes)
 * @param force_target desired normal force [N]; 0 holds the plate short of contact (slip-ready)
 * @param v_supply H-bridge supply [V] (the PWM duty is u / v_supply)
 * @return duty in [-1, 1]; positive closes the clutch
 */
seca_real_t seca_app_step(seca_app_t *a, long counts, seca_real_t force_target, seca_real_t v_supply);

#endif /* SECA_APP_H */
