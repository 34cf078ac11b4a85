/* The firmware's control loop: one seca_app_step per tick of T_s. */
#include "hal.h"

int main(void)
{
    static seca_app_t app; /* statically allocated: no heap */
    seca_app_init(&app, &seca_params_default, (seca_real_t)30);
    while (hal_running()) {
        hal_wait_for_tick();
        hal_set_duty(seca_app_step(&app, hal_encoder_counts(), hal_force_target(), seca_params_default.V_max));
    }
    return hal_finish(&app);
}
