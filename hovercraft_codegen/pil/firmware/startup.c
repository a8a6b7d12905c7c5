/* Reset and fault handling for a Cortex-M4F: the vector table, the FPU enabled before any
 * floating-point instruction, .data copied from flash, .bss zeroed.
 * newlib's crt0 does none of the first three on this core (its first VFP instruction
 * faults), so the firmware links with -nostartfiles and starts here. No constructors
 * (__libc_init_array) are run: the controller needs none. */
#include <stdint.h>

#include "pil_target.h"

int main(void);

/* A .data word that only the copy from flash sets, a .bss word only the zeroing clears
 * (checked by pil_main.c's HELLO). */
volatile uint32_t pil_data_marker = 0x2545F491u;
volatile uint32_t pil_bss_marker;
void pil_reset(void);
void pil_fault(void);

#define CPACR_CP10_CP11_FULL 0x00F00000u  /* CP10 and CP11: bits 20-23 */

/* The 15 system vectors after the initial stack pointer (the linker script writes that);
 * the board's peripheral interrupts stay disabled. */
extern void (*const pil_vectors[15])(void);
__attribute__((section(".isr_vector"), used))
void (*const pil_vectors[15])(void) = {
    pil_reset,                           /* reset */
    pil_fault, pil_fault, pil_fault,     /* NMI, HardFault, MemManage */
    pil_fault, pil_fault,                /* BusFault, UsageFault */
    0, 0, 0, 0,                          /* reserved */
    pil_fault, pil_fault, 0,             /* SVCall, DebugMonitor, reserved */
    pil_fault, pil_fault,                /* PendSV, SysTick */
};

/* Runs before .data and .bss exist and before the FPU is on: integer code only. */
__attribute__((naked, noreturn)) void pil_reset(void) {
    __asm__ volatile(
        "cpsid i\n"                      /* PRIMASK: no handler runs; WFI still wakes */
        "ldr r0, =pil_scb_cpacr\n"       /* CPACR: CP10, CP11 full access */
        "ldr r1, [r0]\n"
        "orr r1, r1, #(0xF << 20)\n"
        "str r1, [r0]\n"
        "dsb\n"
        "isb\n"                          /* the FPU is usable from the next instruction */
        "b pil_start\n");
}

static void copy_words(uint32_t *to, const uint32_t *from, const uint32_t *end) {
    const uint32_t *source = from;
    uint32_t *word = to;
    while (word < end) {
        *word = *source;
        ++word;
        ++source;
    }
}

static void fill_words(uint32_t *to, const uint32_t *end, uint32_t value) {
    uint32_t *word = to;
    while (word < end) {
        *word = value;
        ++word;
    }
}

__attribute__((noreturn, used)) void pil_start(void);

__attribute__((noreturn, used)) void pil_start(void) {
    uint32_t *data = pil_bounds.data_start;  /* the words written: not const, unlike the table */
    uint32_t *bss = pil_bounds.bss_start;
    copy_words(data, pil_bounds.data_load, pil_bounds.data_end);
    fill_words(bss, pil_bounds.bss_end, 0u);
    pil_exit(main());
}

uint32_t pil_fpu_enabled(void) {
    return (pil_scb_cpacr & CPACR_CP10_CP11_FULL) == CPACR_CP10_CP11_FULL;
}

uint32_t pil_stack_size(void) {
    return pil_bounds.stack_bytes;
}

/* Semihosting SYS_EXIT_EXTENDED: QEMU exits with `code`. */
__attribute__((noreturn)) void pil_exit(int code) {
    uint32_t block[2] = {0x20026u, (uint32_t)code};  /* ADP_Stopped_ApplicationExit */
    register uint32_t r0 __asm__("r0") = 0x20u;
    register uint32_t *r1 __asm__("r1") = block;
    __asm__ volatile("bkpt 0xab" : : "r"(r0), "r"(r1) : "memory");
    for (;;) {
    }
}

/* Any exception: report the vector and the stacked PC over the link, then exit 3. */
__attribute__((naked, noreturn)) void pil_fault(void) {
    __asm__ volatile(
        "mrs r0, msp\n"                 /* the exception frame: r0-r3, r12, lr, pc, xpsr */
        "mrs r1, ipsr\n"
        "b pil_fault_report\n");
}

__attribute__((noreturn, used)) void pil_fault_report(const uint32_t *frame, uint32_t ipsr);

__attribute__((noreturn, used)) void pil_fault_report(const uint32_t *frame, uint32_t ipsr) {
    pil_report_fault(ipsr & 0x1FFu, frame[6]);
    pil_exit(PIL_EXIT_FAULT);
}
