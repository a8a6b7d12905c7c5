/* Memory map of QEMU's mps2-an386 (Cortex-M4F), cut to the budget of a 168 MHz part with
 * 1 MiB of flash and 128 KiB of SRAM: code and constants from 0x00000000 (ZBT SSRAM1, which
 * the board maps where a real part has its flash), data, bss and the stack from 0x20000000.
 * On a real board change the two ORIGINs (e.g. FLASH 0x08000000 for an STM32F4) and nothing
 * else: the startup code copies .data from its load address and zeroes .bss itself. */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 1M
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}

STACK_SIZE = 8K;
ENTRY(pil_reset)

/* The registers the firmware uses, as objects at the addresses the board maps them to
 * (pil_target.h declares their types). */
pil_uart0 = 0x40004000;
pil_systick = 0xE000E010;
pil_nvic_iser0 = 0xE000E100;
pil_nvic_icpr0 = 0xE000E280;
pil_scb_cpacr = 0xE000ED88;

SECTIONS
{
    .isr_vector : ALIGN(4) {
        LONG(pil_stack_top)         /* at address 0: the initial SP, */
        KEEP(*(.isr_vector))        /* then the handlers */
    } > FLASH

    .text : ALIGN(4) {
        *(.text*)
        *(.rodata*)
        . = ALIGN(4);
    } > FLASH

    .pil_bounds : ALIGN(4) {        /* the sections' bounds for the startup (pil_target.h) */
        pil_bounds = .;
        LONG(pil_data_load) LONG(pil_data_start) LONG(pil_data_end)
        LONG(pil_bss_start) LONG(pil_bss_end)
        LONG(pil_stack_bottom) LONG(pil_stack_top - pil_stack_bottom)
    } > FLASH

    .ARM.exidx : {                  /* unwinding tables newlib's objects may carry */
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    } > FLASH

    .data : ALIGN(4) {
        pil_data_start = .;
        *(.data*)
        . = ALIGN(4);
        pil_data_end = .;
    } > RAM AT > FLASH
    pil_data_load = LOADADDR(.data);      /* where the startup copies .data from */

    .bss (NOLOAD) : ALIGN(4) {
        pil_bss_start = .;
        *(.bss*)
        *(COMMON)
        . = ALIGN(4);
        pil_bss_end = .;
    } > RAM

    .stack (NOLOAD) : ALIGN(8) {    /* full-descending, 8-byte aligned as the AAPCS requires */
        pil_stack_bottom = .;
        . += STACK_SIZE;
        pil_stack_top = .;
    } > RAM

    /DISCARD/ : { *(.ARM.attributes.discard) }
}
ASSERT(pil_stack_top <= ORIGIN(RAM) + LENGTH(RAM), "data, bss and stack exceed the RAM")
