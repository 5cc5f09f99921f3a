/* The Black Pill pin map of the filtercam controller: every signal, its pin and its electrical polarity. */
/* SPDX-License-Identifier: MIT */
#ifndef FC_STM32_PINS_H
#define FC_STM32_PINS_H

#include <stdint.h>

#include "gpio.h"

/*
 * signal              pin    direction / polarity                          HAL name
 * STEP X,Y,Z,A        PB12..PB15 out, rising edge = step, >= 2 us high     step() bit 0..3
 * DIR  X,Y,Z,A        PB5..PB8   out, high = positive (PINS_DIR_INVERT)    set_dir()
 * ENABLE X,Y,Z,A      PA4..PA7   out, LOW = driver enabled (~EN input)     HAL_OUT_ENABLE0 + a
 * LIMIT X min / max   PB0 / PB1  in, pull-up, switch to GND                HAL_IN_LIMIT_MIN(0) / _MAX(0)
 * LIMIT Y min / max   PB10 / PB4 in, pull-up                               HAL_IN_LIMIT_MIN(1) / _MAX(1)
 * LIMIT Z min         PA15       in, pull-up                               HAL_IN_LIMIT_MIN(2)
 * LIMIT A min         PA2        in, pull-up                               HAL_IN_LIMIT_MIN(3)
 * E-STOP              PA1        in, pull-up, NC loop to GND (open = stop) HAL_IN_ESTOP
 * INTERLOCK           PA0        in, pull-up, closed to GND = safe         HAL_IN_INTERLOCK (board KEY button)
 * DRIVER FAULT        PB9        in, pull-up, open-drain wired-AND         HAL_IN_DRIVER_FAULT
 * CAMERA TRIGGER      PA8        out, level set by the core                HAL_OUT_TRIGGER
 * AUX0 light relay    PB2        out, high = on (board BOOT1 pull-down keeps it off in reset) HAL_OUT_AUX0
 * AUX1 filter slide   PA9        out, high = on (fit a 10 k pull-down)     HAL_OUT_AUX0 + 1
 * status LED          PC13       out, low = lit (on-board)
 * USB D- / D+         PA11/PA12  AF10 OTG_FS
 * kept free           PA3, PA10 (ROM bootloader USART2/USART1 RX: a signal there can keep DFU from starting),
 *                     PA13/PA14 (SWD), PB3 (JTDO), PC14/PC15 (32 kHz crystal), PH0/PH1 (25 MHz crystal)
 *
 * Reset state of every used pin is a floating input (PA15, PB4: pull-up): the stepper drivers' ~EN inputs need
 * their usual pull-up so that a board in reset or in the bootloader leaves the motors disabled.
 */
#define PINS_AXES 4u

#define PINS_STEP_PORT  GPIO_B
#define PINS_STEP_SHIFT 12u  /* STEP of axis a is PB(12 + a): one BSRR write pulses several axes together */
#define PINS_DIR_INVERT 0x0u /* bit a set: axis a's DIR pin is low for the positive direction */

#define PINS_DIR       {{GPIO_B, 5}, {GPIO_B, 6}, {GPIO_B, 7}, {GPIO_B, 8}}
#define PINS_ENABLE    {{GPIO_A, 4}, {GPIO_A, 5}, {GPIO_A, 6}, {GPIO_A, 7}}
#define PINS_TRIGGER   {GPIO_A, 8}
#define PINS_AUX       {{GPIO_B, 2}, {GPIO_A, 9}}
#define PINS_AUX_COUNT 2u
#define PINS_LED       {GPIO_C, 13}
#define PINS_USB_DM    {GPIO_A, 11}
#define PINS_USB_DP    {GPIO_A, 12}
#define PINS_USB_AF    10u

/* Inputs: HAL_IN_* bit number and pin. */
#define PINS_INPUTS                                                                                                    \
    {                                                                                                                  \
        {0, {GPIO_B, 0}},  /* limit X min */                                                                           \
        {1, {GPIO_B, 1}},  /* limit X max */                                                                           \
        {2, {GPIO_B, 10}}, /* limit Y min */                                                                           \
        {3, {GPIO_B, 4}},  /* limit Y max */                                                                           \
        {4, {GPIO_A, 15}}, /* limit Z min */                                                                           \
        {6, {GPIO_A, 2}},  /* limit A min */                                                                           \
        {8, {GPIO_A, 1}},  /* e-stop */                                                                                \
        {9, {GPIO_A, 0}},  /* interlock */                                                                             \
        {12, {GPIO_B, 9}}, /* driver fault */                                                                          \
    }
#define PINS_INPUT_COUNT 9u

/* Configures every pin of the map, outputs first driven to their safe levels (drivers disabled, aux off,
   step low, trigger low, LED off). */
void pins_init(void);

/* Drives the outputs to the safe state: drivers disabled, aux outputs off, step pins low. Register writes only,
   callable from a fault handler. */
void pins_safe(void);

/* Raw levels of the mapped inputs as HAL_IN_* bits (1 = pin high). */
uint32_t pins_read_inputs(void);

/* The HAL_IN_* bits that pins_read_inputs() reports. */
uint32_t pins_inputs_present(void);

/* Level of the DIR pin of axis (PINS_DIR_INVERT already applied by the caller). */
void pins_dir(unsigned axis, int high);

/* Stepper driver of axis enabled (~EN low) or disabled. */
void pins_enable(unsigned axis, int enabled);

/* Aux output i (< PINS_AUX_COUNT) on or off. */
void pins_aux(unsigned i, int on);

/* Camera trigger pin level. */
void pins_trigger(int high);

/* Status LED on or off. */
void pins_led(int on);

#endif
