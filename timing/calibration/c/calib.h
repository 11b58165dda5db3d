/* The calibration harness's interface to the emulator: the counting markers and output.
 *
 * calib_begin() and calib_end() bracket one counted region: the QEMU plugin
 * (insn_count_plugin.c) counts the instructions executed between them. Output goes through
 * Arm semihosting (QEMU: -semihosting-config enable=on,target=native), outside any region.
 * Part of quadcosim (docs/timing.md, "Calibration").
 */
#ifndef QUADCOSIM_CALIB_H
#define QUADCOSIM_CALIB_H

#include <stdint.h>

void calib_begin(void);
void calib_end(void);
void calib_print(const char *text);
void calib_print_int(int32_t value);
void calib_print_float_bits(float value); /* the IEEE bits in hex: exact */
void calib_exit(int status) __attribute__((noreturn));

#endif
