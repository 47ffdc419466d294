/* qemu mps2-an386 (ARM AN386: Cortex-M4 with FPU). ZBT SSRAM1 (4 MiB) at 0x0 holds the code,
   ZBT SSRAM2/3 (4 MiB) at 0x20000000 the data and stack. Only 1 MiB of the latter is declared:
   plenty for the images (the largest user is the bench's preloaded node, whose bus holds 2048
   frames each way), and a small region keeps the stack painting quick. The flash/RAM budgets of
   the board-like image (64 KiB / 16 KiB) are checked by scripts/m4-memory, not by these lengths, so
   the larger test and bench images (reference tables, formatting) still link. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 2M
}
