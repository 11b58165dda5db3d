/* The calibration harness's sections (the board's script defines CODE and DATA first). */
ENTRY(reset_handler)
SECTIONS
{
    .text : {
        KEEP(*(.vectors))
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > CODE
    .data : {
        _data_start = .;
        *(.data .data.*)
        . = ALIGN(4);
        _data_end = .;
    } > DATA AT > CODE
    _data_load = LOADADDR(.data);
    .bss (NOLOAD) : {
        _bss_start = .;
        *(.bss .bss.* COMMON)
        . = ALIGN(4);
        _bss_end = .;
    } > DATA
    _stack_top = ORIGIN(DATA) + LENGTH(DATA);
    /DISCARD/ : { *(.ARM.exidx*) }
}
