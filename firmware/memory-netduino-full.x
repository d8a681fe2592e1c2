/* QEMU's netduinoplus2 with the STM32F405's whole memory: 1 MiB flash at 0x0800_0000 and
   128 KiB SRAM at 0x2000_0000. Used only by the `diag` measurement image, whose boot benchmarks
   and semihosting formatting (its boot benchmarks borrow the image's own learner storage) may
   be over the product budget that memory-netduino.x enforces. */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 1M
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
