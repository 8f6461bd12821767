/* QEMU mps2-an386 (Cortex-M4F): 4 MiB code memory at 0x0, 4 MiB RAM at 0x20000000.
   build.rs writes this as memory.x, with RAM cut to SOAPFILM_RAM_KIB if set. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
