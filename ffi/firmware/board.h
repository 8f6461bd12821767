/* The board around the C firmware on QEMU's mps2-an386: semihosting output and exit,
 * the SysTick instruction clock, the stack's high-water mark. */
#ifndef BOARD_H
#define BOARD_H

#include <stddef.h>
#include <stdint.h>

/* Writes a NUL-terminated string to the host (semihosting SYS_WRITE0). */
void board_write(const char *s);
/* Ends the run: QEMU exits with status 0 when `ok`, 1 otherwise (semihosting SYS_EXIT). */
void board_exit(int ok) __attribute__((noreturn));
/* SysTick's down-counter (24 bits, the core clock: 25 MHz of virtual time in QEMU's
 * mps2-an386; with -icount shift=0 one tick is 40 instructions). */
uint32_t board_ticks(void);
/* Instructions between two readings of board_ticks (less than 2^24 ticks apart). */
uint64_t board_instructions(uint32_t start, uint32_t end);
/* Bytes of the stack used so far (the reset handler painted it). */
size_t board_stack_peak(void);
/* Bytes of static RAM (.data and .bss). */
size_t board_static_ram(void);
/* Bytes of flash the image takes. */
size_t board_flash(void);

#endif
