/* The board interface the example's main loop uses; hal_host.c simulates it, hal_cortex_m4.c maps it to
 * (example) registers of a Cortex-M4F board. */
#ifndef SECA_EXAMPLE_HAL_H
#define SECA_EXAMPLE_HAL_H

#include "seca_app.h"

/** 1 while the loop should run (always on the target). */
int hal_running(void);
/** Block until the next sample instant (a timer at 1 / T_s). */
void hal_wait_for_tick(void);
/** The encoder counter, sampled at the tick. */
long hal_encoder_counts(void);
/** The normal force the transmission control asks for [N]. */
seca_real_t hal_force_target(void);
/** Set the H-bridge PWM: duty in [-1, 1], positive closes the clutch. */
void hal_set_duty(seca_real_t duty);
/** After the loop: the exit status of the program. */
int hal_finish(const seca_app_t *app);

#endif /* SECA_EXAMPLE_HAL_H */
