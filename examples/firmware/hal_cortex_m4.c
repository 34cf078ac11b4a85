/* The board interface on a Cortex-M4F: example register addresses (a timer flag, a quadrature counter, a PWM
 * compare register); adapt them to your board's reference manual. */
#include "hal.h"

#define TICK_FLAG (*(volatile unsigned long *)0x40000010UL)
#define ENCODER_COUNT (*(volatile long *)0x40010024UL)
#define PWM_COMPARE (*(volatile unsigned long *)0x40012c34UL)
#define PWM_DIRECTION (*(volatile unsigned long *)0x40012c38UL)
#define FORCE_TARGET_MN (*(volatile long *)0x20000000UL) /* written by the TCU's communication task, in mN */
#define PWM_TOP 4095UL

int hal_running(void) { return 1; }

void hal_wait_for_tick(void)
{
    while (TICK_FLAG == 0UL) {
    }
    TICK_FLAG = 0UL;
}

long hal_encoder_counts(void) { return ENCODER_COUNT; }

seca_real_t hal_force_target(void) { return (seca_real_t)FORCE_TARGET_MN / (seca_real_t)1000; }

void hal_set_duty(seca_real_t duty)
{
    const seca_real_t magnitude = duty < 0 ? -duty : duty;
    PWM_DIRECTION = duty < 0 ? 1UL : 0UL;
    PWM_COMPARE = (unsigned long)(magnitude * (seca_real_t)PWM_TOP + (seca_real_t)0.5);
}

int hal_finish(const seca_app_t *app) { return app->phase == SECA_APP_SAFE ? 1 : 0; }
