/* Memory map of QEMU's mps2-an386 (ARM MPS2 FPGA board with the AN386 Cortex-M4 image):
   4 MiB of code memory at 0x0000_0000 and 4 MiB of SRAM at 0x2000_0000.
   A real board swaps this file (and board/uart.rs), e.g. an STM32F407:
   FLASH : ORIGIN = 0x08000000, LENGTH = 1M ; RAM : ORIGIN = 0x20000000, LENGTH = 128K */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
