// The firmware on the STM32F411 "Black Pill" with an LSM6DSOX + LIS3MDL pair on I2C1: the
// same node application as every other world, on hal/cortexm/stm32f411's backends. Output:
// the node's stream (binary frames by default, docs/protocol.md) on USART1 at 460800 baud
// to a USB-serial adapter or a Bluetooth SPP module; commands (docs/protocol.md section 11)
// on USART1's RX. Wiring: hal/cortexm/README.md.
#include "app/node.hpp"
#include "board.hpp"
#include "drivers/lis3mdl.hpp"
#include "drivers/lsm6dsox.hpp"
#include "hal/cortexm/mmio.hpp"
#include "hal/cortexm/startup.hpp"

namespace {
constexpr std::uint32_t kBaud = 460800;  // 285 Hz × ~31-byte frames ≈ 89 kbit/s on the wire
}

int main() {
  // A clock tree that does not come up (the PLL does not lock): reset and try again.
  if (f411::board_init() != hal::Status::Ok) marg_board_fault(0);
  static f411::SysTickClock clock;
  clock.start();
  static f411::Usart1Sink uart(clock, kBaud);
  uart.init();
  static f411::I2c1 i2c(clock);
  i2c.init();
  static f411::ExtiDataReady drdy(clock);
  drdy.init();
  static f411::FlashStorage storage(clock);
  static drivers::Lsm6dsox imu(i2c, clock, drivers::lsm6dsox::kAddrSa0Low);
  static drivers::Lis3mdl mag(i2c, clock, drivers::lis3mdl::kAddrSa1Low);
  static app::Node node(imu, mag, drdy, clock, uart, &storage, app::NodeConfig{});

  // The watchdog (f411::Iwdg: 4 s nominal, 2.7 s at the fastest LSI) from here on: start-up
  // and every sample kick it; a hang anywhere resets the board.
  // Its prescaler and reload not taken (the LSI domain never answered): the board would reset
  // at the reset reload's much shorter timeout in the middle of the start-up; reset now.
  if (f411::Iwdg::start() != hal::Status::Ok) marg_board_fault(0x120);
  // No accelerometer/gyro: try again every second (a loose connector, a board powered late).
  // Settings the filter cannot run are not retried: no stream at all rather than one that
  // says "not initialised" forever (the build's NodeConfig{} is runnable; node tests check it),
  // and no watchdog kick either, so the board resets and says so again.
  while (node.start() != hal::Status::Ok) {
    if (node.startup().filter == hal::Status::Unsupported) for (;;) clock.sleep_us(1000000);
    f411::Iwdg::kick();
    clock.sleep_us(1000000);
    f411::Iwdg::kick();
  }
  node.set_downlink(&f411::usart1_rx());
  for (;;) {
    const hal::Status s = node.step();
    (void)s;  // every outcome is counted by the node and flagged in the stream
    f411::Iwdg::kick();
    if (node.reboot_requested()) {
      clock.sleep_us(2000);  // the ack's last bytes leave the UART first
      hal::cm::wr(hal::cm::scs::kScbAircr, 0x05FA0004u);  // VECTKEY | SYSRESETREQ
      for (;;) {
      }
    }
  }
}
