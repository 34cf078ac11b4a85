/* Cortex-M4F reset for qemu mps2-an386: vector table at 0, FPU on, then newlib's crt0 (rdimon). */
extern void _start(void);
extern void seca_pil_stack_top(void); /* not a function: the linker script sets it to the top of the RAM */
void seca_pil_reset(void);
void seca_pil_fault(void);
void seca_pil_reset(void) {
    *(volatile unsigned long *)0xE000ED88UL |= 0xFUL << 20; /* CPACR: CP10, CP11 full access */
    __asm__ volatile("dsb\n\tisb");
    _start();
}
void seca_pil_fault(void) { /* semihosting SYS_EXIT, ADP_Stopped_RunTimeError: qemu exits with status 1 */
    __asm__ volatile("movs r0, #0x18\n\tldr r1, =0x20023\n\tbkpt 0xab");
    for (;;) {}
}
__attribute__((section(".vectors"), used)) static void (*const vectors[16])(void) = {
    seca_pil_stack_top, seca_pil_reset, seca_pil_fault, seca_pil_fault, seca_pil_fault, seca_pil_fault,
    seca_pil_fault, 0, 0, 0, 0, seca_pil_fault, seca_pil_fault, 0, seca_pil_fault, seca_pil_fault};
