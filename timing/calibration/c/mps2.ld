/* QEMU mps2-an386 (Cortex-M4) and mps2-an500 (Cortex-M7): 4 MiB SSRAM for code at 0, 4 MiB
 * for data at 0x20000000. */
MEMORY
{
    CODE (rx) : ORIGIN = 0x00000000, LENGTH = 4096K
    DATA (rwx) : ORIGIN = 0x20000000, LENGTH = 4096K
}
INCLUDE sections.ld
