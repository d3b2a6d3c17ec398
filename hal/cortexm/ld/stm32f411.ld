/* STM32F411CE (Black Pill v2/v3): 512 KiB flash in sectors 0-3 of 16 KiB, 4 of 64 KiB,
 * 5-7 of 128 KiB (RM0383 3.3, table 4), 128 KiB SRAM at 0x20000000.
 *   sector 0 (0x08000000, 16 KiB): vector table only (the boot address)
 *   sectors 1-2 (0x08004000, 2 x 16 KiB): calibration record slots A and B (calib/ab_store.hpp),
 *                                   erased/written at run time, one sector per slot
 *   sectors 3-7 (0x0800C000..):    code and constants
 * Small sectors for the calibration keep an erase short (16 KiB: ~0.25 s typ.), and two of them
 * let a write cut off by power loss leave the other slot, the previous record, intact. */
MEMORY
{
  FLASH0 (rx)  : ORIGIN = 0x08000000, LENGTH = 16K
  CALIB  (r)   : ORIGIN = 0x08004000, LENGTH = 32K
  FLASH  (rx)  : ORIGIN = 0x0800C000, LENGTH = 464K
  RAM    (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}
REGION_ALIAS("VECTORS", FLASH0);
MARG_STACK_SIZE = 8K;
marg_calib_sector_start = ORIGIN(CALIB);
marg_calib_sector_size = LENGTH(CALIB);
INCLUDE common.ld
