/* Memory map of QEMU's netduinoplus2 (STM32F405RG: 1 MiB flash at 0x0800_0000, aliased at 0;
   128 KiB SRAM at 0x2000_0000; 64 KiB CCM at 0x1000_0000, unused). The lengths are the
   project's budget (BENCHMARKS.md, "Firmware": 128 KiB flash, 96 KiB RAM), not the chip's, so
   an image over the budget fails to link; the stack starts at the top of the 96 KiB. */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 128K
  RAM   : ORIGIN = 0x20000000, LENGTH = 96K
}
