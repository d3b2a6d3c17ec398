// I2C1 master, polled (RM0383 18.3.3 master transmitter / receiver sequences, including the
// 1-, 2- and N-byte reception endings the F4's I2C needs to NACK the last byte in time).
#include "board.hpp"
#include "hal/cortexm/mmio.hpp"
#include "regs.hpp"

using hal::cm::rd;
using hal::cm::wr;

namespace f411 {
namespace {
constexpr std::uint32_t kBase = i2c::kI2c1;
constexpr std::uint32_t kCr1 = kBase + i2c::kCr1;
constexpr std::uint32_t kSr1 = kBase + i2c::kSr1;
constexpr std::uint32_t kSr2 = kBase + i2c::kSr2;
constexpr std::uint32_t kDr = kBase + i2c::kDr;
constexpr std::int64_t kWaitUs = 2000;  ///< any one flag: far above a byte time at 400 kHz
constexpr unsigned kScl = 6, kSda = 7;  // PB6, PB7
constexpr std::uint32_t kPort = gpio::kB;

void pins_mode(std::uint32_t mode) {  // 01 general-purpose output, 10 alternate function
  hal::cm::modify(kPort + gpio::kModer, (3u << (2 * kScl)) | (3u << (2 * kSda)),
                  (mode << (2 * kScl)) | (mode << (2 * kSda)));
}
void line(unsigned pin, bool high) { wr(kPort + gpio::kBsrr, high ? (1u << pin) : (1u << (pin + 16))); }
bool sda_high() { return (rd(kPort + gpio::kIdr) & (1u << kSda)) != 0; }
}  // namespace

hal::Status I2c1::bus_clear() {
  // Both lines released (open-drain output high: the pull-ups hold them) before the pins
  // leave the peripheral, so switching the mode puts no edge on the bus.
  line(kScl, true);
  line(kSda, true);
  pins_mode(1u);  // OTYPER (open-drain) and the pull-ups stay as board_init set them
  clock_.sleep_us(5);
  hal::Status s = hal::Status::Ok;
  if (!sda_high()) {
    ++bus_clears_;
    // A slave in the middle of a read holds SDA low for its 0 bits: clock it out, up to one
    // byte and the acknowledge (9 pulses), until it lets go.
    for (int i = 0; i < 9 && !sda_high(); ++i) {
      line(kScl, false);
      clock_.sleep_us(5);
      line(kScl, true);
      clock_.sleep_us(5);
    }
    if (sda_high()) {
      // STOP: SDA low then high while SCL is high; every slave is back to idle.
      line(kSda, false);
      clock_.sleep_us(5);
      line(kSda, true);
      clock_.sleep_us(5);
    } else {
      ++bus_stuck_;
      s = hal::Status::BusError;
    }
  }
  pins_mode(2u);
  return s;
}

void I2c1::init() {
  (void)bus_clear();  // counted; a bus that stays stuck fails every transfer, which the node counts
  // Reset the peripheral, then: FREQ = 48 (APB1 MHz); fast mode 400 kHz with DUTY 0:
  // T_high = CCR·T_pclk, T_low = 2·CCR·T_pclk → CCR = 48 MHz / (3 · 400 kHz) = 40;
  // TRISE = 300 ns / T_pclk + 1 = 15 (fast-mode maximum rise time).
  hal::cm::set_bits(rcc::kApb1Rstr, 1u << 21);
  hal::cm::clear_bits(rcc::kApb1Rstr, 1u << 21);
  wr(kBase + i2c::kCr1, i2c::kCr1Swrst);
  wr(kBase + i2c::kCr1, 0);
  wr(kBase + i2c::kCr2, kApb1Hz / 1000000u);
  wr(kBase + i2c::kCcr, i2c::kCcrFast | 40u);
  wr(kBase + i2c::kTrise, 15u);
  wr(kCr1, i2c::kCr1Pe);
}

hal::Status I2c1::fail(hal::Status s) {
  hal::cm::set_bits(kCr1, i2c::kCr1Stop);
  wr(kSr1, 0);  // clear AF/BERR/ARLO/OVR (rc_w0)
  if (s != hal::Status::Nack) {
    // Bus error, lost arbitration or a stuck flag: start the peripheral over.
    ++recoveries_;
    init();
  }
  return s;
}

hal::Status I2c1::wait_sr1(std::uint32_t mask) {
  const std::int64_t deadline = clock_.now_us() + kWaitUs;
  for (;;) {
    const std::uint32_t sr1 = rd(kSr1);
    if (sr1 & mask) return hal::Status::Ok;
    if (sr1 & i2c::kSr1Af) return hal::Status::Nack;
    if (sr1 & (i2c::kSr1Berr | i2c::kSr1Arlo | i2c::kSr1Ovr)) return hal::Status::BusError;
    if (clock_.now_us() > deadline) return hal::Status::Timeout;
  }
}

hal::Status I2c1::start_addr(std::uint8_t addr_rw) {
  hal::cm::set_bits(kCr1, i2c::kCr1Start);
  hal::Status s = wait_sr1(i2c::kSr1Sb);
  if (s != hal::Status::Ok) return s;
  wr(kDr, addr_rw);
  return wait_sr1(i2c::kSr1Addr);
}

hal::Status I2c1::transfer(std::uint8_t addr, hal::ConstBytes tx, hal::Bytes rx) {
  if (addr > 0x7F || (tx.empty() && rx.empty())) return hal::Status::InvalidArg;
  const std::int64_t deadline = clock_.now_us() + kWaitUs;
  while (rd(kSr2) & i2c::kSr2Busy) {
    if (clock_.now_us() > deadline) return fail(hal::Status::Timeout);
  }
  hal::Status s = hal::Status::Ok;
  if (!tx.empty()) {
    s = start_addr(static_cast<std::uint8_t>(addr << 1));
    if (s != hal::Status::Ok) return fail(s);
    (void)rd(kSr1);
    (void)rd(kSr2);  // ADDR cleared by reading SR1 then SR2
    for (const std::uint8_t b : tx) {
      s = wait_sr1(i2c::kSr1Txe);
      if (s != hal::Status::Ok) return fail(s);
      wr(kDr, b);
    }
    s = wait_sr1(i2c::kSr1Btf);
    if (s != hal::Status::Ok) return fail(s);
    if (rx.empty()) {
      hal::cm::set_bits(kCr1, i2c::kCr1Stop);
      return hal::Status::Ok;
    }
  }
  // Read phase (after a repeated start when something was written).
  const std::size_t n = rx.size();
  if (n == 2) hal::cm::set_bits(kCr1, i2c::kCr1Pos | i2c::kCr1Ack);
  else hal::cm::set_bits(kCr1, i2c::kCr1Ack);
  s = start_addr(static_cast<std::uint8_t>((addr << 1) | 1u));
  if (s != hal::Status::Ok) {
    hal::cm::clear_bits(kCr1, i2c::kCr1Pos | i2c::kCr1Ack);
    return fail(s);
  }
  if (n == 1) {
    hal::cm::clear_bits(kCr1, i2c::kCr1Ack);
    (void)rd(kSr1);
    (void)rd(kSr2);
    hal::cm::set_bits(kCr1, i2c::kCr1Stop);
    s = wait_sr1(i2c::kSr1Rxne);
    if (s != hal::Status::Ok) return fail(s);
    rx[0] = static_cast<std::uint8_t>(rd(kDr));
    return hal::Status::Ok;
  }
  if (n == 2) {
    (void)rd(kSr1);
    (void)rd(kSr2);
    hal::cm::clear_bits(kCr1, i2c::kCr1Ack);  // with POS: the NACK goes on the second byte
    s = wait_sr1(i2c::kSr1Btf);
    if (s != hal::Status::Ok) return fail(s);
    hal::cm::set_bits(kCr1, i2c::kCr1Stop);
    rx[0] = static_cast<std::uint8_t>(rd(kDr));
    rx[1] = static_cast<std::uint8_t>(rd(kDr));
    hal::cm::clear_bits(kCr1, i2c::kCr1Pos);
    return hal::Status::Ok;
  }
  (void)rd(kSr1);
  (void)rd(kSr2);
  std::size_t i = 0;
  for (; i + 3 < n; ++i) {
    s = wait_sr1(i2c::kSr1Rxne);
    if (s != hal::Status::Ok) return fail(s);
    rx[i] = static_cast<std::uint8_t>(rd(kDr));
  }
  // Three left: byte N-2 in DR and N-1 in the shift register (BTF) before the NACK.
  s = wait_sr1(i2c::kSr1Btf);
  if (s != hal::Status::Ok) return fail(s);
  hal::cm::clear_bits(kCr1, i2c::kCr1Ack);
  rx[i++] = static_cast<std::uint8_t>(rd(kDr));
  s = wait_sr1(i2c::kSr1Btf);
  if (s != hal::Status::Ok) return fail(s);
  hal::cm::set_bits(kCr1, i2c::kCr1Stop);
  rx[i++] = static_cast<std::uint8_t>(rd(kDr));
  s = wait_sr1(i2c::kSr1Rxne);
  if (s != hal::Status::Ok) return fail(s);
  rx[i] = static_cast<std::uint8_t>(rd(kDr));
  return hal::Status::Ok;
}

}  // namespace f411
