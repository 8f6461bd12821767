/* The board around the C firmware on QEMU's mps2-an386 (Cortex-M4F): the vector table,
 * the reset handler (FPU on, .data copied, .bss zeroed, stack painted), semihosting and
 * SysTick. */
#include "board.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack, _flash_end;
int main(void);

#define STACK_PAINT 0x5afe57acu
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define CPACR (*(volatile uint32_t *)0xE000ED88u)

static uint32_t semihost(uint32_t op, uint32_t arg) {
    register uint32_t r0 __asm__("r0") = op;
    register uint32_t r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void board_write(const char *s) { semihost(0x04, (uint32_t)s); }

void board_exit(int ok) {
    /* ADP_Stopped_ApplicationExit, or ADP_Stopped_RunTimeErrorUnknown. */
    semihost(0x18, ok ? 0x20026u : 0x20024u);
    for (;;) {
    }
}

uint32_t board_ticks(void) { return SYST_CVR; }

uint64_t board_instructions(uint32_t start, uint32_t end) {
    return (uint64_t)((start - end) & 0x00ffffffu) * 40u;
}

size_t board_stack_peak(void) {
    const uint32_t *p = &_ebss;
    while (p < &_estack && *p == STACK_PAINT) p++;
    return (size_t)((const char *)&_estack - (const char *)p);
}

size_t board_static_ram(void) { return (size_t)((char *)&_ebss - (char *)&_sdata); }

size_t board_flash(void) { return (size_t)((char *)&_flash_end) + (size_t)((char *)&_edata - (char *)&_sdata); }

void reset_handler(void) {
    CPACR |= 0xfu << 20; /* CP10, CP11: the FPU, before any float instruction */
    __asm__ volatile("dsb\n isb" ::: "memory");
    for (uint32_t *s = &_sidata, *d = &_sdata; d < &_edata;) *d++ = *s++;
    for (uint32_t *d = &_sbss; d < &_ebss;) *d++ = 0;
    /* Paint the stack below this frame, to find its high-water mark later. */
    uint32_t *sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    for (uint32_t *d = &_ebss; d < sp - 16;) *d++ = STACK_PAINT;
    SYST_RVR = 0x00ffffffu;
    SYST_CVR = 0;
    SYST_CSR = 0x5; /* enabled, core clock, no interrupt */
    board_exit(main() == 0);
}

static void fault_handler(void) {
    board_write("c-firmware: fault\n");
    board_exit(0);
}

__attribute__((section(".vectors"), used)) static void (*const vectors[16])(void) = {
    (void (*)(void))&_estack, reset_handler, fault_handler, fault_handler,
    fault_handler,            fault_handler, fault_handler, 0,
    0,                        0,             0,             fault_handler,
    fault_handler,            0,             fault_handler, fault_handler,
};
