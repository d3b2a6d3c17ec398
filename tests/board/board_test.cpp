// The Black Pill board code on the host against the STM32F411 register models (sim/f411):
// clock tree and pins, SysTick time, I2C1's RM0383 sequences against a chip model (START /
// ADDR / BTF / STOP, the 1-, 2- and N-byte reception endings), NACK, timeouts, bus clear,
// the EXTI data-ready wait and USART1. Not a real board: see hal/cortexm/README.md.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "board.hpp"
#include "drivers/lsm6dsox_registers.hpp"
#include "sim/bus.hpp"
#include "sim/clock.hpp"
#include "sim/f411_machine.hpp"
#include "sim/irq.hpp"
#include "sim/lsm6dsox_model.hpp"

namespace {

using sim::f411::BusEvent;
constexpr std::uint8_t kImu = drivers::lsm6dsox::kAddrSa0Low;
constexpr auto kWhoAmI = static_cast<std::uint8_t>(drivers::lsm6dsox::Reg::WHO_AM_I);

struct Board : ::testing::Test {
  sim::VirtualClock clock{1000};
  sim::VirtualBus bus;
  sim::Lsm6dsoxModel imu{clock};
  sim::f411::Machine m{clock, bus};
  f411::SysTickClock systick;
  f411::I2c1 i2c{systick};

  void SetUp() override {
    bus.attach(kImu, imu);
    ASSERT_EQ(f411::board_init(), hal::Status::Ok);
    systick.start();
    i2c.init();
    m.clear_bus_events();
    // The board's µs count starts at systick.start() (and its millisecond counter is the
    // board code's own static): the offset to the model's time.
    offset_us = systick.now_us() - m.now_ns() / 1000;
  }
  /// The model's time in the board clock's terms.
  [[nodiscard]] std::int64_t board_us(std::int64_t model_ns) const { return model_ns / 1000 + offset_us; }
  std::int64_t offset_us = 0;
  void TearDown() override { EXPECT_TRUE(m.violations().empty()) << sim::f411::join(m.violations()); }

  /// The events as a compact string: S start, A/a address acked/not, W/w write, R/r read
  /// (acked / not acknowledged), P stop.
  [[nodiscard]] std::string trace() {
    m.advance_ns(20000);  // a STOP the code asked for goes out after it returned
    std::string s;
    for (const BusEvent& e : m.bus_events()) {
      switch (e.kind) {
        case BusEvent::Start: s += 'S'; break;
        case BusEvent::Address: s += e.ack ? 'A' : 'a'; break;
        case BusEvent::Write: s += 'W'; break;
        case BusEvent::Read: s += e.ack ? 'R' : 'r'; break;
        case BusEvent::Stop: s += 'P'; break;
      }
    }
    return s;
  }
};

TEST_F(Board, ClockTreeAndPinsAsRm0383Asks) {
  // board_init's order is checked by the model as it goes (latency before the switch, scale 1
  // above 84 MHz, clocks on before a peripheral is touched): TearDown sees no violation.
  EXPECT_EQ(m.sysclk_hz(), f411::kSysClkHz);
  EXPECT_EQ(m.apb1_hz(), f411::kApb1Hz);
  EXPECT_EQ(m.apb2_hz(), f411::kApb2Hz);
  EXPECT_EQ(m.reg(0x40023C00u) & 0xFu, 3u);  // FLASH_ACR LATENCY 3 WS
  const std::uint32_t gb = 0x40020400u, ga = 0x40020000u;
  EXPECT_EQ((m.reg(gb + 0x00) >> 12) & 0xFu, 0xAu);  // PB6, PB7 alternate function
  EXPECT_EQ((m.reg(gb + 0x20) >> 24) & 0xFFu, 0x44u);  // AF4 = I2C1
  EXPECT_EQ((m.reg(gb + 0x04) >> 6) & 3u, 3u);  // open-drain
  EXPECT_EQ((m.reg(ga + 0x00) >> 18) & 0xFu, 0xAu);  // PA9, PA10 AF
  EXPECT_EQ((m.reg(ga + 0x24) >> 4) & 0xFFu, 0x77u);  // AF7 = USART1
  EXPECT_EQ(m.reg(gb + 0x00) & 3u, 0u);   // PB0 input
  EXPECT_EQ(m.reg(gb + 0x0C) & 3u, 2u);   // pull-down
}

TEST(BoardInit, APllThatNeverLocksIsATimeoutNotAHang) {
  sim::VirtualClock clock{1000};
  sim::VirtualBus bus;
  sim::f411::Machine m{clock, bus};
  m.pll_never_locks(true);
  const std::int64_t t0 = m.now_ns();
  EXPECT_EQ(f411::board_init(), hal::Status::Timeout);
  EXPECT_EQ(m.sysclk_hz(), 16000000u);  // still on the HSI: not switched to a dead PLL
  // kClockPolls reads of RCC_CR (100 ns each in the model), then it gives up.
  EXPECT_GE(m.now_ns() - t0, static_cast<std::int64_t>(f411::kClockPolls) * sim::f411::Machine::kAccessNs);
  EXPECT_TRUE(m.violations().empty()) << sim::f411::join(m.violations());
}

TEST_F(Board, I2cTimingRegistersGive400kHz) {
  EXPECT_EQ(m.reg(0x40005404u) & 0x3Fu, 48u);     // CR2 FREQ = APB1 MHz
  EXPECT_EQ(m.reg(0x4000541Cu), 0x8000u | 40u);   // CCR: F/S, DUTY 0, 40
  EXPECT_EQ(m.reg(0x40005420u), 15u);             // TRISE: 300 ns · 48 MHz + 1
  EXPECT_NEAR(m.i2c_scl_hz(), 400000.0, 1.0);
}

TEST_F(Board, SysTickTimeFollowsTheModelAcrossMillisecondEdges) {
  // now_us() against the model's time at every 5 ns around many millisecond edges, with
  // interrupts masked (as the EXTI handler calls it) and unmasked.
  for (int masked = 0; masked < 2; ++masked) {
    for (int edge = 0; edge < 20; ++edge) {
      const std::int64_t target = (m.now_ns() / 1000000 + 2) * 1000000 - 400;
      m.advance_ns(target - m.now_ns());
      for (int k = 0; k < 160; ++k) {
        if (masked) m.cpsid();
        const std::int64_t before = m.now_ns();
        const std::int64_t t = systick.now_us();
        const std::int64_t after = m.now_ns();
        if (masked) m.cpsie();
        ASSERT_GE(t, board_us(before) - 2) << "masked " << masked << " at " << before;
        ASSERT_LE(t, board_us(after) + 2) << "masked " << masked << " at " << before;
        m.advance_ns(5);
      }
    }
  }
}

TEST_F(Board, WriteIsStartAddressRegisterDataStop) {
  ASSERT_EQ(i2c.write_reg(kImu, 0x10, 0x5A), hal::Status::Ok);
  EXPECT_EQ(trace(), "SAWWP");
  ASSERT_EQ(m.bus_events().size(), 5u);
  EXPECT_EQ(m.bus_events()[1].value, kImu << 1);
  EXPECT_EQ(m.bus_events()[2].value, 0x10);
  EXPECT_EQ(m.bus_events()[3].value, 0x5A);
  EXPECT_EQ(imu.peek(0x10), 0x5A);
}

TEST_F(Board, ReadsOfEveryLengthEndWithNackThenStop) {
  // CTRL1_XL..CTRL10_C (0x10-0x19) are plain read/write; the LSM6DSOX increments the address.
  const std::uint8_t vals[10] = {0x11, 0x22, 0x04, 0x44, 0x55, 0x66, 0x77, 0x88, 0x99, 0x20};
  std::uint8_t tx[11] = {0x10};
  for (int i = 0; i < 10; ++i) tx[i + 1] = vals[i];  // CTRL3_C = 0x04 keeps IF_INC on
  ASSERT_EQ(i2c.transfer(kImu, hal::ConstBytes(tx, 11), hal::Bytes()), hal::Status::Ok);
  for (std::size_t n = 1; n <= 10; ++n) {
    m.advance_ns(20000);  // the previous STOP
    m.clear_bus_events();
    std::uint8_t rx[10] = {};
    ASSERT_EQ(i2c.read_regs(kImu, 0x10, hal::Bytes(rx, n)), hal::Status::Ok) << n;
    for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(rx[i], vals[i]) << "n " << n << " byte " << i;
    // Register address written, repeated START, n bytes clocked: all acknowledged but the last.
    EXPECT_EQ(trace(), "SAWSA" + std::string(n - 1, 'R') + "rP") << "n " << n;
  }
  std::uint8_t who = 0;
  ASSERT_EQ(i2c.read_regs(kImu, kWhoAmI, hal::Bytes(&who, 1)), hal::Status::Ok);
  EXPECT_EQ(who, drivers::lsm6dsox::kWhoAmIValue);
  EXPECT_EQ(i2c.recoveries(), 0u);
}

TEST_F(Board, AbsentAddressIsNackedAndStopped) {
  std::uint8_t v = 0;
  EXPECT_EQ(i2c.read_regs(0x50, 0x00, hal::Bytes(&v, 1)), hal::Status::Nack);
  EXPECT_EQ(trace(), "SaP");
  EXPECT_EQ(i2c.recoveries(), 0u);  // a NACK is an answer, not a fault of the peripheral
  m.clear_bus_events();
  ASSERT_EQ(i2c.read_regs(kImu, kWhoAmI, hal::Bytes(&v, 1)), hal::Status::Ok);
  EXPECT_EQ(v, drivers::lsm6dsox::kWhoAmIValue);
  EXPECT_EQ(trace(), "SAWSArP");
}

TEST_F(Board, ChipFaultsBecomeBusEvents) {
  // The model's NACK fault NACKs the read address; its timeout fault holds SCL for ever.
  sim::Fault nack;
  nack.kind = sim::FaultKind::Nack;
  nack.count = 1;
  imu.faults().add(nack);
  std::uint8_t v = 0;
  EXPECT_EQ(i2c.read_regs(kImu, kWhoAmI, hal::Bytes(&v, 1)), hal::Status::Nack);
  EXPECT_EQ(trace(), "SAWSaP");
  imu.faults().clear();
  sim::Fault to;
  to.kind = sim::FaultKind::Timeout;
  to.count = 1;
  imu.faults().add(to);
  m.clear_bus_events();
  const std::int64_t t0 = m.now_ns();
  EXPECT_EQ(i2c.read_regs(kImu, kWhoAmI, hal::Bytes(&v, 1)), hal::Status::Timeout);
  const std::int64_t waited = m.now_ns() - t0;
  EXPECT_GT(waited, 2000000);   // the 2 ms bound of one flag wait
  EXPECT_LT(waited, 3000000);
  EXPECT_EQ(i2c.recoveries(), 1u);  // the peripheral is reset (APB1RSTR) and set up again
  m.clear_bus_events();
  ASSERT_EQ(i2c.read_regs(kImu, kWhoAmI, hal::Bytes(&v, 1)), hal::Status::Ok);
  EXPECT_EQ(v, drivers::lsm6dsox::kWhoAmIValue);
}

TEST_F(Board, APeripheralThatNeverSetsAFlagTimesOut) {
  m.i2c_freeze(true);  // no flag is set any more: SB never comes
  std::uint8_t v = 0;
  const std::int64_t t0 = m.now_ns();
  EXPECT_EQ(i2c.read_regs(kImu, 0x0F, hal::Bytes(&v, 1)), hal::Status::Timeout);
  EXPECT_LT(m.now_ns() - t0, 3000000);
  m.i2c_freeze(false);
  EXPECT_EQ(i2c.recoveries(), 1u);
  ASSERT_EQ(i2c.read_regs(kImu, 0x0F, hal::Bytes(&v, 1)), hal::Status::Ok);
}

TEST_F(Board, BusClearClocksOutAStuckSlave) {
  m.hold_sda(3);  // released after 3 SCL pulses
  const int pulses0 = m.scl_pulses();
  EXPECT_EQ(i2c.bus_clear(), hal::Status::Ok);
  EXPECT_EQ(m.scl_pulses() - pulses0, 3);
  EXPECT_EQ(m.gpio_stops(), 1);  // then a STOP
  EXPECT_EQ(i2c.bus_clears(), 1u);
  EXPECT_EQ(i2c.bus_stuck(), 0u);
  EXPECT_EQ((m.reg(0x40020400u) >> 12) & 0xFu, 0xAu);  // pins back to I2C1
  std::uint8_t v = 0;
  ASSERT_EQ(i2c.read_regs(kImu, 0x0F, hal::Bytes(&v, 1)), hal::Status::Ok);

  m.hold_sda(-1);  // never released: 9 pulses, then BusError
  const int pulses1 = m.scl_pulses();
  EXPECT_EQ(i2c.bus_clear(), hal::Status::BusError);
  EXPECT_EQ(m.scl_pulses() - pulses1, 9);
  EXPECT_EQ(i2c.bus_stuck(), 1u);
  m.hold_sda(0);
  const int pulses2 = m.scl_pulses();
  EXPECT_EQ(i2c.bus_clear(), hal::Status::Ok);  // SDA high: nothing to do
  EXPECT_EQ(m.scl_pulses(), pulses2);
  EXPECT_EQ(i2c.bus_clears(), 2u);
}

TEST_F(Board, SdaHeldLowMidRunIsTimedOutThenCleared) {
  m.hold_sda(5);
  std::uint8_t v = 0;
  // BUSY stays set: the transfer gives up after its bound, init() clears the bus.
  EXPECT_EQ(i2c.read_regs(kImu, 0x0F, hal::Bytes(&v, 1)), hal::Status::Timeout);
  EXPECT_EQ(i2c.bus_clears(), 1u);
  EXPECT_EQ(i2c.bus_stuck(), 0u);
  ASSERT_EQ(i2c.read_regs(kImu, 0x0F, hal::Bytes(&v, 1)), hal::Status::Ok);
  EXPECT_EQ(v, drivers::lsm6dsox::kWhoAmIValue);
}

TEST_F(Board, InvalidArgumentsTouchNoRegister) {
  EXPECT_EQ(i2c.transfer(0x80, hal::ConstBytes(), hal::Bytes()), hal::Status::InvalidArg);
  std::uint8_t b = 0;
  EXPECT_EQ(i2c.transfer(0x80, hal::ConstBytes(&b, 1), hal::Bytes()), hal::Status::InvalidArg);
  EXPECT_EQ(i2c.transfer(kImu, hal::ConstBytes(), hal::Bytes()), hal::Status::InvalidArg);
  EXPECT_TRUE(m.bus_events().empty());
}

// --- EXTI data-ready ----------------------------------------------------------------------

/// Rising edges on a line at given times (a stand-in for the IMU's INT1).
class EdgeSource final : public sim::Timed {
 public:
  EdgeSource(sim::VirtualClock& c, std::vector<std::int64_t> at) : clock_(c), at_(std::move(at)) { clock_.add(*this); }
  ~EdgeSource() override { clock_.remove(*this); }
  [[nodiscard]] std::int64_t next_event_us() const override { return i_ < at_.size() ? at_[i_] : sim::kNever; }
  void run_event(std::int64_t t) override {
    line.rising_edge(t);
    ++i_;
  }
  sim::IrqLine line;

 private:
  sim::VirtualClock& clock_;
  std::vector<std::int64_t> at_;
  std::size_t i_ = 0;
};

TEST_F(Board, DataReadyWaitWakesAtTheEdgeAtEveryPhase) {
  // Edges at phases spread over the millisecond: if an edge between the pending check and WFI
  // were lost, it would be served at the next SysTick, up to 1 ms late.
  std::vector<std::int64_t> at;
  const std::int64_t t0 = m.now_ns() / 1000 + 100;
  for (int i = 0; i < 300; ++i) at.push_back(t0 + 2400 * i + (i * 37) % 1000);
  EdgeSource src(clock, at);
  m.connect_pb0(&src.line);
  f411::ExtiDataReady drdy(systick);
  drdy.init();
  for (std::size_t i = 0; i < at.size(); ++i) {
    std::int64_t t = 0;
    std::uint32_t missed = 9;
    ASSERT_EQ(drdy.wait(10000, t, missed), hal::Status::Ok) << i;
    EXPECT_EQ(missed, 0u);
    EXPECT_GE(t, at[i] + offset_us);
    EXPECT_LE(t, at[i] + offset_us + 2) << "edge " << i;  // stamped in the handler, at once
    EXPECT_LE(m.now_ns() / 1000, at[i] + 5) << i;  // and the wait returned at once
  }
  EXPECT_EQ(m.exti0_handled(), at.size());
  std::int64_t t = 0;
  std::uint32_t missed = 0;
  const std::int64_t before = m.now_ns();
  EXPECT_EQ(drdy.wait(3000, t, missed), hal::Status::Timeout);
  EXPECT_NEAR(static_cast<double>(m.now_ns() - before), 3.0e6, 1.1e6);  // SysTick resolution
  m.connect_pb0(nullptr);
}

TEST_F(Board, DataReadyEdgeRightAfterTheSysTickWakeUpIsNotLost) {
  // The race of ExtiDataReady::wait: SysTick wakes the wait, it finds no edge, and an edge
  // comes before it executes WFI again. Edges swept in 20 ns steps over the 3 µs after the
  // SysTick interrupt: the wait must return at each of them, not at the next SysTick.
  f411::ExtiDataReady drdy(systick);
  drdy.init();
  for (int i = 0; i < 150; ++i) {
    const std::int64_t edge = m.next_systick_ns() + 2000000 + 20 * i;  // two ms ahead
    m.pb0_edge_at_ns(edge);
    std::int64_t t = 0;
    std::uint32_t missed = 0;
    ASSERT_EQ(drdy.wait(10000, t, missed), hal::Status::Ok) << i;
    ASSERT_LE(m.now_ns() - edge, 5000) << "edge " << 20 * i << " ns after the SysTick interrupt";
  }
}

TEST_F(Board, DataReadyCountsEdgesItDidNotWaitFor) {
  const std::int64_t t0 = m.now_ns() / 1000 + 50;
  EdgeSource src(clock, {t0, t0 + 500, t0 + 1000});
  m.connect_pb0(&src.line);
  f411::ExtiDataReady drdy(systick);
  drdy.init();
  m.advance_ns(2000000);  // all three arrive while nobody waits
  std::int64_t t = 0;
  std::uint32_t missed = 0;
  ASSERT_EQ(drdy.wait(1000, t, missed), hal::Status::Ok);
  EXPECT_EQ(missed, 2u);
  EXPECT_NEAR(static_cast<double>(t), static_cast<double>(t0 + 1000 + offset_us), 2.0);  // the latest edge's time
  m.connect_pb0(nullptr);
}

// --- USART1 -------------------------------------------------------------------------------

TEST_F(Board, UsartSendsAtTheBaudRateAndReceivesByInterrupt) {
  f411::Usart1Sink uart(systick, 460800);
  uart.init();
  EXPECT_EQ(m.reg(0x40011008u), 208u);  // 96 MHz / 460800 = 208.3: mantissa 13, fraction 0
  const std::uint8_t msg[5] = {1, 2, 3, 0xFE, 0};
  const std::int64_t t0 = m.now_ns();
  ASSERT_EQ(uart.write(hal::ConstBytes(msg, 5)), hal::Status::Ok);
  EXPECT_EQ(m.usart_tx(), std::vector<std::uint8_t>(msg, msg + 5));
  // The first byte goes to the shift register, the second to DR; the other three each wait
  // one byte time (10 bits at 96 MHz / 208) for TXE.
  EXPECT_NEAR(static_cast<double>(m.now_ns() - t0), 3 * 10 * 208 / 96.0e-3, 1500.0);
  m.usart_receive({0x10, 0x20, 0x30});
  m.advance_ns(200000);
  std::uint8_t buf[8] = {};
  std::size_t n = 0;
  ASSERT_EQ(f411::usart1_rx().read(hal::Bytes(buf, 8), n), hal::Status::Ok);
  ASSERT_EQ(n, 3u);
  EXPECT_EQ(buf[0], 0x10);
  EXPECT_EQ(buf[2], 0x30);
  // With interrupts masked for 3 byte times the USART overruns: the loss is counted.
  const std::uint32_t lost0 = f411::usart1_rx_lost();
  m.cpsid();
  m.usart_receive({1, 2, 3});
  for (int i = 0; i < 1000; ++i) m.advance_ns(100);
  m.cpsie();
  EXPECT_EQ(f411::usart1_rx_lost() - lost0, 1u);
  ASSERT_EQ(f411::usart1_rx().read(hal::Bytes(buf, 8), n), hal::Status::Ok);
  EXPECT_EQ(n, 1u);
}

}  // namespace
