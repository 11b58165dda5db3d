/* Bare-metal start-up for the calibration harness on an emulated Cortex-M4F or M7: vector
 * table, reset (data copied, bss zeroed, FPU enabled), semihosting output and exit, and the
 * counting markers. Part of quadcosim (docs/timing.md, "Calibration"). */
#include <stddef.h>
#include <stdint.h>

#include "calib.h"

extern uint32_t _stack_top, _data_load, _data_start, _data_end, _bss_start, _bss_end;
int main(void);

enum { SYS_WRITE0 = 0x04, SYS_EXIT = 0x18, ADP_STOPPED_APPLICATION_EXIT = 0x20026,
       ADP_STOPPED_RUNTIME_ERROR = 0x20023 };

static int semihost(int operation, const void *argument) {
    register int r0 __asm__("r0") = operation;
    register const void *r1 __asm__("r1") = argument;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

/* noipa: never inlined, cloned or folded into one another, so each keeps its own address */
__attribute__((noipa)) void calib_begin(void) { __asm__ volatile("nop" ::: "memory"); }
__attribute__((noipa)) void calib_end(void) { __asm__ volatile("nop\n\tnop" ::: "memory"); }

void calib_print(const char *text) { semihost(SYS_WRITE0, text); }

void calib_print_int(int32_t value) {
    char text[12];
    char *p = text + sizeof text - 1;
    uint32_t magnitude = value < 0 ? 0u - (uint32_t)value : (uint32_t)value;
    *p = '\0';
    do {
        *--p = (char)('0' + magnitude % 10u);
        magnitude /= 10u;
    } while (magnitude);
    if (value < 0) {
        *--p = '-';
    }
    calib_print(p);
}

void calib_print_float_bits(float value) {
    union { float f; uint32_t u; } bits = {value};
    char text[9];
    for (int i = 0; i < 8; ++i) {
        text[i] = "0123456789abcdef"[(bits.u >> (28 - 4 * i)) & 0xfu];
    }
    text[8] = '\0';
    calib_print(text);
}

void calib_exit(int status) {
    semihost(SYS_EXIT, (const void *)(uintptr_t)(status == 0 ? ADP_STOPPED_APPLICATION_EXIT
                                                             : ADP_STOPPED_RUNTIME_ERROR));
    for (;;) {
    }
}

static void reset_handler(void) {
    uint32_t *source = &_data_load;
    for (uint32_t *target = &_data_start; target < &_data_end;) {
        *target++ = *source++;
    }
    for (uint32_t *target = &_bss_start; target < &_bss_end;) {
        *target++ = 0;
    }
    volatile uint32_t *cpacr = (volatile uint32_t *)0xE000ED88u;
    *cpacr |= 0xFu << 20; /* CP10 and CP11: full access to the FPU */
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    calib_exit(main());
}

static void fault_handler(void) {
    calib_print("calib: fault\n");
    calib_exit(1);
}

/* the vector table as words: the initial stack pointer, then the handlers' addresses */
#define HANDLER(function) ((uintptr_t)(function))
__attribute__((section(".vectors"), used)) static const uintptr_t vectors[16] = {
    (uintptr_t)&_stack_top,  HANDLER(reset_handler), HANDLER(fault_handler),
    HANDLER(fault_handler),  HANDLER(fault_handler), HANDLER(fault_handler),
    HANDLER(fault_handler),  0,                      0,
    0,                       0,                      HANDLER(fault_handler),
    HANDLER(fault_handler),  0,                      HANDLER(fault_handler),
    HANDLER(fault_handler),
};
