/* The 45 Hz loop on the target, driven over UART0: each tick the host sends the tick index
 * and the measurement, the target computes its reference and its command with the
 * generated controller and answers with the command, the status, the observer and the
 * SysTick counts of both calls. Everything the loop calls besides the controller is inline,
 * so the painted stack below the loop's frame measures the controller's stack alone. */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "hovercraft_f32.h"
#include "pil_target.h"

#define UART_TX_FULL 1u
#define UART_RX_FULL 2u
#define UART_TX_RX_ENABLE 3u
#define UART_RX_INTERRUPT 8u
#define UART0_RX_IRQ 0u
#define SYST_ENABLE_CPU_CLOCK 5u
#define SYST_MASK 0xFFFFFFu

#define INLINE static inline __attribute__((always_inline))

INLINE void uart_init(void) {
    pil_uart0.bauddiv = 16u;
    pil_uart0.ctrl = UART_TX_RX_ENABLE | UART_RX_INTERRUPT;
    pil_nvic_iser0 = 1u << UART0_RX_IRQ;  /* only to wake WFI: PRIMASK keeps the handler out */
}

INLINE void uart_put(uint8_t byte) {
    while ((pil_uart0.state & UART_TX_FULL) != 0u) {
    }
    pil_uart0.data = byte;
}

/* Sleep until a byte arrives: the emulator's instruction clock does not run while waiting. */
INLINE uint8_t uart_get(void) {
    uint8_t byte;
    while ((pil_uart0.state & UART_RX_FULL) == 0u) {
        __asm__ volatile("wfi");
    }
    byte = (uint8_t)pil_uart0.data;
    pil_uart0.intstatus = UART_RX_FULL;
    pil_nvic_icpr0 = 1u << UART0_RX_IRQ;
    return byte;
}

INLINE void send(uint8_t opcode, const uint8_t *payload, uint32_t size) {
    uint32_t i;
    uart_put(opcode);
    for (i = 0; i < size; ++i) {
        uart_put(payload[i]);
    }
}

INLINE void receive(uint8_t *payload, uint32_t size) {
    uint32_t i;
    for (i = 0; i < size; ++i) {
        payload[i] = uart_get();
    }
}

/* The frames are little-endian: integers by shifts, reals by their bytes (a view as unsigned
 * char, the one an object may be read or written through). */
INLINE void put_u32(uint8_t *at, uint32_t value) {
    at[0] = (uint8_t)(value & 0xFFu);
    at[1] = (uint8_t)((value >> 8) & 0xFFu);
    at[2] = (uint8_t)((value >> 16) & 0xFFu);
    at[3] = (uint8_t)((value >> 24) & 0xFFu);
}

INLINE uint32_t get_u32(const uint8_t *at) {
    return (uint32_t)at[0] | ((uint32_t)at[1] << 8) | ((uint32_t)at[2] << 16)
         | ((uint32_t)at[3] << 24);
}

INLINE void put_f32(uint8_t *at, float value) {
    const unsigned char *bytes = (const unsigned char *)&value;
    uint32_t i;
    for (i = 0u; i < 4u; ++i) {
        at[i] = bytes[i];
    }
}

INLINE float get_f32(const uint8_t *at) {
    float value = 0.0F;
    unsigned char *bytes = (unsigned char *)&value;
    uint32_t i;
    for (i = 0u; i < 4u; ++i) {
        bytes[i] = at[i];
    }
    return value;
}

INLINE uint32_t counts_between(uint32_t before, uint32_t after) {
    return (before - after) & SYST_MASK;  /* SysTick counts down */
}

/* Startup checks: a .data word that only the copy from flash sets, a .bss word only the
 * zeroing clears (the loader leaves RAM as QEMU found it, a real part leaves it random). */
INLINE uint32_t checks(void) {
    return ((pil_data_marker == 0x2545F491u) ? PIL_CHECK_DATA : 0u)
         | ((pil_bss_marker == 0u) ? PIL_CHECK_BSS : 0u)
         | ((pil_fpu_enabled() != 0u) ? PIL_CHECK_FPU : 0u);
}

INLINE void hello(void) {
    uint8_t frame[PIL_HELLO_BYTES];
    uint32_t a;
    uint32_t b;
    uint32_t c;
    put_u32(frame, PIL_VERSION);
    put_u32(&frame[4], checks());
    a = pil_systick.cvr;
    b = pil_systick.cvr;
    __asm__ volatile(".rept %c0\n\tnop\n\t.endr" : : "i"(PIL_CALIBRATION_NOPS));
    c = pil_systick.cvr;
    put_u32(&frame[8], counts_between(a, b));
    put_u32(&frame[12], counts_between(b, c));
    put_u32(&frame[16], pil_stack_size());
    send((uint8_t)PIL_OP_HELLO, frame, sizeof frame);
}

INLINE void read_measurement(const uint8_t *payload, hovercraft_f32_measurement *y) {
    y->p[0] = get_f32(payload);
    y->p[1] = get_f32(&payload[4]);
    y->psi = get_f32(&payload[8]);
    y->omega = get_f32(&payload[12]);
}

INLINE void put_observer(uint8_t *at, const hovercraft_f32_observer *x) {
    put_f32(at, x->p_hat[0]);
    put_f32(&at[4], x->p_hat[1]);
    put_f32(&at[8], x->v_hat[0]);
    put_f32(&at[12], x->v_hat[1]);
    put_f32(&at[16], x->fv_hat[0]);
    put_f32(&at[20], x->fv_hat[1]);
    put_f32(&at[24], x->psi_hat);
    put_f32(&at[28], x->omega_hat);
    put_f32(&at[32], x->fomega_hat);
    put_f32(&at[36], x->missed);
}

/* Paint from the bottom of the stack up to `top` word by word (no library call); the
 * number of words painted. */
INLINE uint32_t paint(const uint32_t *top) {
    volatile uint32_t *word = pil_bounds.stack_bottom;
    uint32_t painted = 0u;
    while (&word[painted] < top) {
        word[painted] = PIL_STACK_PAINT;
        ++painted;
    }
    return painted;
}

/* The bytes of the `painted` words that the calls since have written (the stack grows
 * down from the top: the paint still there is at the bottom). */
INLINE uint32_t unpainted_below(uint32_t painted) {
    const volatile uint32_t *word = pil_bounds.stack_bottom;
    uint32_t intact = 0u;
    while ((intact < painted) && (word[intact] == PIL_STACK_PAINT)) {
        ++intact;
    }
    return (painted - intact) * 4u;
}

/* Serves the host's frames until END (exit 0) or an unexpected opcode (PIL_EXIT_PROTOCOL). */
int main(void) {
    hovercraft_f32_observer observer;
    hovercraft_f32_measurement y;
    hovercraft_f32_reference ref;
    hovercraft_f32_command command;
    uint8_t in[PIL_STEP_BYTES] = {0};
    uint8_t out[PIL_COMMAND_BYTES] = {0};
    uint32_t *top;
    uint32_t painted;
    uint32_t ticks = 0u;
    uint32_t tick;
    uint32_t before;
    uint32_t middle;
    uint32_t after;
    hovercraft_f32_status status;
    int exit_code = -1;  /* serving until END or an unexpected opcode */

    (void)memset(&observer, 0, sizeof observer);
    __asm__ volatile("mov %0, sp" : "=r"(top));
    painted = paint(top);
    uart_init();
    pil_systick.rvr = SYST_MASK;
    pil_systick.cvr = 0u;
    pil_systick.csr = SYST_ENABLE_CPU_CLOCK;
    hello();
    while (exit_code < 0) {
        uint8_t opcode = uart_get();
        if (opcode == (uint8_t)PIL_OP_INIT) {
            receive(in, PIL_INIT_BYTES);
            read_measurement(in, &y);
            status = hovercraft_f32_init(&observer, &y);
            put_u32(out, (uint32_t)status);
            put_observer(&out[4], &observer);
            send(PIL_OP_OBSERVER, out, PIL_OBSERVER_BYTES);
        } else if (opcode == (uint8_t)PIL_OP_STEP) {
            receive(in, PIL_STEP_BYTES);
            tick = get_u32(in);
            read_measurement(&in[4], &y);
            before = pil_systick.cvr;
            hovercraft_f32_reference_at((float)tick / HOVERCRAFT_F32_RATE_HZ, &ref, NULL);
            middle = pil_systick.cvr;
            status = hovercraft_f32_step(&observer, &y, &ref, &command);
            after = pil_systick.cvr;
            put_u32(out, (uint32_t)status);
            put_f32(&out[4], command.thrust);
            put_f32(&out[8], command.torque);
            put_observer(&out[12], &observer);
            put_u32(&out[52], counts_between(before, middle));
            put_u32(&out[56], counts_between(middle, after));
            send(PIL_OP_COMMAND, out, PIL_COMMAND_BYTES);
            ++ticks;
        } else if (opcode == (uint8_t)PIL_OP_END) {
            receive(in, PIL_END_BYTES);
            put_u32(out, unpainted_below(painted));
            put_u32(&out[4], ticks);
            send(PIL_OP_REPORT, out, PIL_REPORT_BYTES);
            exit_code = 0;
        } else {
            put_u32(out, opcode);
            send(PIL_OP_ERROR, out, PIL_ERROR_BYTES);
            exit_code = PIL_EXIT_PROTOCOL;
        }
    }
    return exit_code;
}

void pil_report_fault(uint32_t exception, uint32_t pc) {
    uint8_t frame[PIL_FAULT_BYTES];
    put_u32(frame, exception);
    put_u32(&frame[4], pc);
    send((uint8_t)PIL_OP_FAULT, frame, sizeof frame);
}
