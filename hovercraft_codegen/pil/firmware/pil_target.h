/* The processor-in-the-loop target: the link protocol (read by the host too, from this
 * file) and the services of the startup code. */
#ifndef PIL_TARGET_H
#define PIL_TARGET_H

#include <stdint.h>

/* Link protocol over UART0, little-endian, one opcode byte then a fixed-size payload. */
#define PIL_VERSION 2
#define PIL_OP_HELLO 0x48     /* target: version, startup checks, calibration, stack size */
#define PIL_OP_INIT 0x49      /* host: the measurement struct (float32) */
#define PIL_OP_STEP 0x53      /* host: tick index (uint32), then the measurement */
#define PIL_OP_END 0x45       /* host: no payload */
#define PIL_END_BYTES 0
#define PIL_OP_OBSERVER 0x4F  /* target: status (int32), the observer struct (float32) */
#define PIL_OP_COMMAND 0x43   /* target: status, thrust, torque, observer, counts of reference_at and step */
#define PIL_OP_REPORT 0x52    /* target: stack bytes used below the loop's frame, ticks run */
#define PIL_OP_FAULT 0x46     /* target: exception number, stacked PC */
#define PIL_OP_ERROR 0x58     /* target: the unexpected opcode */
#define PIL_HELLO_BYTES 20
#define PIL_INIT_BYTES 16
#define PIL_STEP_BYTES 20
#define PIL_OBSERVER_BYTES 44
#define PIL_COMMAND_BYTES 60
#define PIL_REPORT_BYTES 8
#define PIL_FAULT_BYTES 8
#define PIL_ERROR_BYTES 4

/* Startup checks reported in HELLO (bits). */
#define PIL_CHECK_DATA 1u     /* .data was copied from flash */
#define PIL_CHECK_BSS 2u      /* .bss was zeroed */
#define PIL_CHECK_FPU 4u      /* CP10/CP11 enabled */

/* SysTick calibration: counts of two back-to-back reads, and around this many NOPs. */
#define PIL_CALIBRATION_NOPS 1000

#define PIL_STACK_PAINT 0xC5ACCE55u
#define PIL_EXIT_FAULT 3
#define PIL_EXIT_PROTOCOL 2

/* The sections' bounds, words the linker script writes (mps2_an386.ld, .pil_bounds). */
typedef struct {
    const uint32_t *data_load;  /* where .data's initial values are in flash */
    uint32_t *data_start;
    uint32_t *data_end;
    uint32_t *bss_start;
    uint32_t *bss_end;
    uint32_t *stack_bottom;
    uint32_t stack_bytes;
} pil_section_bounds;

extern const pil_section_bounds pil_bounds;

/* The registers used, objects the linker script places at their addresses. */
typedef struct {
    volatile uint32_t data;
    volatile uint32_t state;
    volatile uint32_t ctrl;
    volatile uint32_t intstatus;
    volatile uint32_t bauddiv;
} pil_uart_registers;

typedef struct {
    volatile uint32_t csr;  /* control and status */
    volatile uint32_t rvr;  /* reload value */
    volatile uint32_t cvr;  /* current value */
} pil_systick_registers;

extern pil_uart_registers pil_uart0;
extern pil_systick_registers pil_systick;
extern volatile uint32_t pil_nvic_iser0;  /* interrupt set-enable, IRQ 0-31 */
extern volatile uint32_t pil_nvic_icpr0;  /* interrupt clear-pending, IRQ 0-31 */
extern volatile uint32_t pil_scb_cpacr;   /* coprocessor access control */

/* A .data word that only the copy from flash sets, a .bss word only the zeroing clears
 * (startup.c). */
extern volatile uint32_t pil_data_marker;
extern volatile uint32_t pil_bss_marker;

void pil_exit(int code) __attribute__((noreturn));
void pil_report_fault(uint32_t exception, uint32_t pc);
uint32_t pil_fpu_enabled(void);
uint32_t pil_stack_size(void);

#endif /* PIL_TARGET_H */
