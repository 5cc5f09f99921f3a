/* Pin map set-up, safe state and input sampling for the Black Pill (pins.h has the table and polarities). */
/* SPDX-License-Identifier: MIT */
#include "pins.h"

typedef struct {
    uint8_t bit;
    gpio_pin_t pin;
} pins_input_t;

static const gpio_pin_t pin_dir[PINS_AXES] = PINS_DIR;
static const gpio_pin_t pin_enable[PINS_AXES] = PINS_ENABLE;
static const gpio_pin_t pin_aux[PINS_AUX_COUNT] = PINS_AUX;
static const gpio_pin_t pin_trigger = PINS_TRIGGER;
static const gpio_pin_t pin_led = PINS_LED;
static const pins_input_t pin_in[PINS_INPUT_COUNT] = PINS_INPUTS;

void pins_safe(void)
{
    GPIO_PORT(PINS_STEP_PORT)->BSRR = 0xFu << (PINS_STEP_SHIFT + 16u);
    for (unsigned a = 0; a < PINS_AXES; a++) {
        gpio_write(pin_enable[a], 1); /* ~EN high: disabled */
    }
    for (unsigned i = 0; i < PINS_AUX_COUNT; i++) {
        gpio_write(pin_aux[i], 0);
    }
}

void pins_init(void)
{
    gpio_clocks_on();
    /* Output levels first (ODR via BSRR), then the mode switch: no glitch to the wrong level. */
    pins_safe();
    gpio_write(pin_trigger, 0);
    gpio_write(pin_led, 1);
    for (unsigned a = 0; a < PINS_AXES; a++) {
        gpio_setup((gpio_pin_t){PINS_STEP_PORT, (uint8_t)(PINS_STEP_SHIFT + a)}, GPIO_MODE_OUTPUT, GPIO_PULL_NONE,
                   GPIO_SPEED_HIGH, 0u);
        gpio_setup(pin_dir[a], GPIO_MODE_OUTPUT, GPIO_PULL_NONE, GPIO_SPEED_HIGH, 0u);
        gpio_setup(pin_enable[a], GPIO_MODE_OUTPUT, GPIO_PULL_NONE, GPIO_SPEED_LOW, 0u);
    }
    for (unsigned i = 0; i < PINS_AUX_COUNT; i++) {
        gpio_setup(pin_aux[i], GPIO_MODE_OUTPUT, GPIO_PULL_NONE, GPIO_SPEED_LOW, 0u);
    }
    gpio_setup(pin_trigger, GPIO_MODE_OUTPUT, GPIO_PULL_NONE, GPIO_SPEED_HIGH, 0u);
    gpio_setup(pin_led, GPIO_MODE_OUTPUT, GPIO_PULL_NONE, GPIO_SPEED_LOW, 0u);
    for (unsigned i = 0; i < PINS_INPUT_COUNT; i++) {
        gpio_setup(pin_in[i].pin, GPIO_MODE_INPUT, GPIO_PULL_UP, GPIO_SPEED_LOW, 0u);
    }
}

uint32_t pins_read_inputs(void)
{
    uint32_t a = GPIO_PORT(GPIO_A)->IDR, b = GPIO_PORT(GPIO_B)->IDR;
    uint32_t out = 0u;
    for (unsigned i = 0; i < PINS_INPUT_COUNT; i++) {
        uint32_t idr = pin_in[i].pin.port == GPIO_A ? a : b;
        out |= ((idr >> pin_in[i].pin.pin) & 1u) << pin_in[i].bit;
    }
    return out;
}

uint32_t pins_inputs_present(void)
{
    uint32_t out = 0u;
    for (unsigned i = 0; i < PINS_INPUT_COUNT; i++) {
        out |= 1u << pin_in[i].bit;
    }
    return out;
}

void pins_led(int on)
{
    gpio_write(pin_led, !on);
}

void pins_dir(unsigned axis, int high)
{
    gpio_write(pin_dir[axis], high);
}

void pins_enable(unsigned axis, int enabled)
{
    gpio_write(pin_enable[axis], !enabled);
}

void pins_aux(unsigned i, int on)
{
    gpio_write(pin_aux[i], on);
}

void pins_trigger(int high)
{
    gpio_write(pin_trigger, high);
}
