/* Linker script of the firmware for qemu-system-arm's mps2-an386 and mps2-an500 boards:
 * SSRAM1 at 0x00000000 (4 MiB, what -kernel loads: used as flash, the vector table at 0),
 * SSRAM2 at 0x20000000 (4 MiB: .data, .bss and the stack, which grows down from the top). */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

ENTRY(fw_reset)

SECTIONS
{
    .isr_vector : { KEEP(*(.isr_vector)) } > FLASH
    .text : {
        *(.text .text.*)
        *(.rodata .rodata.*)
        KEEP(*(.init)) KEEP(*(.fini))
    } > FLASH
    .ARM.exidx : { *(.ARM.exidx .ARM.exidx.* .gnu.linkonce.armexidx.*) } > FLASH
    /* the embedded input rows, apart so that the image's flash can be counted without them */
    .fw_inputs : { KEEP(*(.fw_inputs .fw_inputs.*)) } > FLASH
    .data : {
        . = ALIGN(8);
        __data_start = .;
        *(.data .data.*)
        . = ALIGN(8);
        __data_end = .;
    } > RAM AT > FLASH
    __data_load = LOADADDR(.data);
    .bss (NOLOAD) : {
        . = ALIGN(8);
        __bss_start = .;
        *(.bss .bss.*) *(COMMON)
        . = ALIGN(8);
        __bss_end = .;
    } > RAM
    end = .;
    __stack_top = ORIGIN(RAM) + LENGTH(RAM);
}
