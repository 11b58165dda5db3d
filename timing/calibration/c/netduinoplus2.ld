/* QEMU netduinoplus2 (STM32F405): 1 MiB flash at 0x08000000 (aliased at 0), 128 KiB SRAM. */
MEMORY
{
    CODE (rx) : ORIGIN = 0x08000000, LENGTH = 1024K
    DATA (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}
INCLUDE sections.ld
