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

#define UART0_DATA (*(volatile uint32_t *)0x40004000u)
#define UART0_STATE (*(volatile uint32_t *)0x40004004u)
#define UART0_CTRL (*(volatile uint32_t *)0x40004008u)
#define UART0_INTSTATUS (*(volatile uint32_t *)0x4000400Cu)
#define UART0_BAUDDIV (*(volatile uint32_t *)0x40004010u)
#define UART_TX_FULL 1u
#define UART_RX_FULL 2u
#define UART_TX_RX_ENABLE 3u
#define UART_RX_INTERRUPT 8u
#define UART0_RX_IRQ 0u
#define NVIC_ISER0 (*(volatile uint32_t *)0xE000E100u)
#define NVIC_ICPR0 (*(volatile uint32_t *)0xE000E280u)
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SYST_ENABLE_CPU_CLOCK 5u
#define SYST_MASK 0xFFFFFFu

#define INLINE static inline __attribute__((always_inline))

INLINE void uart_init(void) {
    UART0_BAUDDIV = 16u;
    UART0_CTRL = UART_TX_RX_ENABLE | UART_RX_INTERRUPT;
    NVIC_ISER0 = 1u << UART0_RX_IRQ;  /* only to wake WFI: PRIMASK keeps the handler out */
}

INLINE void uart_put(uint8_t byte) {
    while (UART0_STATE & UART_TX_FULL) {
    }
    UART0_DATA = byte;
}

/* Sleep until a byte arrives: the emulator's instruction clock does not run while waiting. */
INLINE uint8_t uart_get(void) {
    uint8_t byte;
    while (!(UART0_STATE & UART_RX_FULL)) {
        __asm__ volatile("wfi");
    }
    byte = (uint8_t)UART0_DATA;
    UART0_INTSTATUS = UART_RX_FULL;
    NVIC_ICPR0 = 1u << UART0_RX_IRQ;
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

INLINE void put_u32(uint8_t *at, uint32_t value) {
    (void)memcpy(at, &value, 4);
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
    a = SYST_CVR;
    b = SYST_CVR;
    __asm__ volatile(".rept 1000\n\tnop\n\t.endr");
    c = SYST_CVR;
    put_u32(&frame[8], counts_between(a, b));
    put_u32(&frame[12], counts_between(b, c));
    put_u32(&frame[16], pil_stack_size());
    send((uint8_t)PIL_OP_HELLO, frame, sizeof frame);
}

INLINE void read_measurement(const uint8_t *payload, hovercraft_f32_measurement *y) {
    (void)memcpy(y->p, payload, 8);
    (void)memcpy(&y->psi, &payload[8], 4);
    (void)memcpy(&y->omega, &payload[12], 4);
}

INLINE void put_observer(uint8_t *at, const hovercraft_f32_observer *x) {
    (void)memcpy(at, x->p_hat, 8);
    (void)memcpy(&at[8], x->v_hat, 8);
    (void)memcpy(&at[16], x->fv_hat, 8);
    (void)memcpy(&at[24], &x->psi_hat, 4);
    (void)memcpy(&at[28], &x->omega_hat, 4);
    (void)memcpy(&at[32], &x->fomega_hat, 4);
    (void)memcpy(&at[36], &x->missed, 4);
}

extern uint32_t pil_stack_bottom[];  /* the linker script's */

/* Paint from the bottom of the stack up to `top` word by word (no library call). */
INLINE void paint(const uint32_t *top) {
    volatile uint32_t *word = pil_stack_bottom;
    while (word < top) {
        *word = PIL_STACK_PAINT;
        ++word;
    }
}

INLINE uint32_t unpainted_below(const uint32_t *top) {
    const volatile uint32_t *word = pil_stack_bottom;
    uint32_t painted = 0u;
    while ((&word[painted] < top) && (word[painted] == PIL_STACK_PAINT)) {
        ++painted;
    }
    return (uint32_t)((uintptr_t)top - (uintptr_t)&word[painted]);
}

int main(void) {
    hovercraft_f32_observer observer;
    hovercraft_f32_measurement y;
    hovercraft_f32_reference ref;
    hovercraft_f32_command command;
    uint8_t in[PIL_STEP_BYTES] = {0};
    uint8_t out[PIL_COMMAND_BYTES] = {0};
    uint32_t *top;
    uint32_t ticks = 0u;
    uint32_t tick;
    uint32_t before;
    uint32_t middle;
    uint32_t after;
    hovercraft_f32_status status;

    (void)memset(&observer, 0, sizeof observer);
    __asm__ volatile("mov %0, sp" : "=r"(top));
    paint(top);
    uart_init();
    SYST_RVR = SYST_MASK;
    SYST_CVR = 0u;
    SYST_CSR = SYST_ENABLE_CPU_CLOCK;
    hello();
    for (;;) {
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
            (void)memcpy(&tick, in, 4);
            read_measurement(&in[4], &y);
            before = SYST_CVR;
            hovercraft_f32_reference_at((float)tick / HOVERCRAFT_F32_RATE_HZ, &ref, NULL);
            middle = SYST_CVR;
            status = hovercraft_f32_step(&observer, &y, &ref, &command);
            after = SYST_CVR;
            put_u32(out, (uint32_t)status);
            (void)memcpy(&out[4], &command.thrust, 4);
            (void)memcpy(&out[8], &command.torque, 4);
            put_observer(&out[12], &observer);
            put_u32(&out[52], counts_between(before, middle));
            put_u32(&out[56], counts_between(middle, after));
            send(PIL_OP_COMMAND, out, PIL_COMMAND_BYTES);
            ++ticks;
        } else if (opcode == (uint8_t)PIL_OP_END) {
            put_u32(out, unpainted_below(top));
            put_u32(&out[4], ticks);
            send(PIL_OP_REPORT, out, PIL_REPORT_BYTES);
            return 0;
        } else {
            put_u32(out, opcode);
            send(PIL_OP_ERROR, out, PIL_ERROR_BYTES);
            return PIL_EXIT_PROTOCOL;
        }
    }
}

void pil_report_fault(uint32_t exception, uint32_t pc) {
    uint8_t frame[PIL_FAULT_BYTES];
    put_u32(frame, exception);
    put_u32(&frame[4], pc);
    send((uint8_t)PIL_OP_FAULT, frame, sizeof frame);
}
