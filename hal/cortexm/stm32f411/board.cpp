// STM32F411 Black Pill: clocks, pins, SysTick time base, EXTI data-ready, vector table and
// the board hooks. See board.hpp; register facts from RM0383.
#include "board.hpp"

#include "hal/cortexm/mmio.hpp"
#include "hal/cortexm/startup.hpp"
#include "regs.hpp"

using hal::cm::rd;
using hal::cm::wr;

namespace {
f411::ExtiDataReady* g_drdy = nullptr;
volatile std::uint32_t g_ms = 0;
constexpr std::uint32_t kTicksPerMs = f411::kSysClkHz / 1000u;

void pin_mode(std::uint32_t port, unsigned pin, std::uint32_t mode, std::uint32_t af, bool open_drain,
              std::uint32_t pull) {
  hal::cm::modify(port + f411::gpio::kModer, 3u << (2 * pin), mode << (2 * pin));
  hal::cm::modify(port + f411::gpio::kOtyper, 1u << pin, (open_drain ? 1u : 0u) << pin);
  hal::cm::modify(port + f411::gpio::kOspeedr, 3u << (2 * pin), 2u << (2 * pin));  // fast
  hal::cm::modify(port + f411::gpio::kPupdr, 3u << (2 * pin), pull << (2 * pin));
  const std::uint32_t afr = port + (pin < 8 ? f411::gpio::kAfrl : f411::gpio::kAfrh);
  const unsigned s = 4 * (pin % 8);
  hal::cm::modify(afr, 0xFu << s, af << s);
}

/// Polls until (reg & mask) == want, at most f411::kClockPolls reads.
bool wait_field(std::uint32_t reg, std::uint32_t mask, std::uint32_t want) {
  for (std::uint32_t i = 0; i < f411::kClockPolls; ++i)
    if ((rd(reg) & mask) == want) return true;
  return false;
}
}  // namespace

extern "C" void marg_default_handler();
extern "C" void EXTI0_IRQHandler() {
  if (rd(f411::exti::kPr) & 1u) {
    wr(f411::exti::kPr, 1u);  // write 1 to clear
    if (g_drdy != nullptr) g_drdy->on_edge();
  }
}
extern "C" void SysTick_Handler() { g_ms = g_ms + 1; }
extern "C" void USART1_IRQHandler();  // usart_flash.cpp: RX into the downlink ring

// Device vectors after the 16 core ones: EXTI0 at position 6, USART1 at 37, the rest to the
// default handler.
namespace {
using Vector = void (*)();
struct IrqTable {
  Vector v[f411::irq::kCount];
};
constexpr IrqTable make_table() {
  IrqTable t{};
  for (auto& e : t.v) e = marg_default_handler;
  t.v[f411::irq::kExti0] = EXTI0_IRQHandler;
  t.v[f411::irq::kUsart1] = USART1_IRQHandler;
  return t;
}
}  // namespace
extern "C" __attribute__((section(".isr_vector.irq"), used)) const IrqTable marg_irq_vectors = make_table();

namespace f411 {

hal::Status board_init() {
  // Power interface clock, regulator scale 1 (needed above 84 MHz: PWR_CR VOS = 11).
  hal::cm::set_bits(rcc::kApb1Enr, 1u << 28);
  (void)rd(rcc::kApb1Enr);
  hal::cm::modify(0x40007000u, 3u << 14, 3u << 14);
  // Flash: 3 wait states for 90-100 MHz at 2.7-3.6 V (RM0383 table 5), prefetch + caches.
  wr(flash::kAcr, 3u | (1u << 8) | (1u << 9) | (1u << 10));
  if (!wait_field(flash::kAcr, 0xFu, 3u)) return hal::Status::Timeout;
  // PLL from HSI: 16 MHz / M 8 = 2 MHz, × N 96 = 192 MHz VCO, / P 2 = 96 MHz, / Q 4 = 48 MHz.
  wr(rcc::kPllCfgr, 8u | (96u << 6) | (0u << 16) | (0u << 22) | (4u << 24));
  hal::cm::set_bits(rcc::kCr, 1u << 24);  // PLLON
  if (!wait_field(rcc::kCr, 1u << 25, 1u << 25)) return hal::Status::Timeout;  // PLLRDY
  // AHB /1, APB1 /2 (PPRE1 = 100), APB2 /1; then switch SYSCLK to the PLL.
  hal::cm::modify(rcc::kCfgr, (0xFu << 4) | (7u << 10) | (7u << 13), (4u << 10));
  hal::cm::modify(rcc::kCfgr, 3u, 2u);
  if (!wait_field(rcc::kCfgr, 3u << 2, 2u << 2)) return hal::Status::Timeout;  // SWS = PLL
  // GPIOA, GPIOB, GPIOC clocks; SYSCFG (EXTI routing); I2C1; USART1.
  hal::cm::set_bits(rcc::kAhb1Enr, 0x7u);
  hal::cm::set_bits(rcc::kApb2Enr, (1u << 14) | (1u << 4));
  hal::cm::set_bits(rcc::kApb1Enr, 1u << 21);
  (void)rd(rcc::kApb1Enr);
  // Pins: PB6 SCL / PB7 SDA AF4 open-drain with pull-ups (the breakouts have their own too);
  // PA9 USART1_TX / PA10 USART1_RX AF7; PB0 input, pull-down, for LSM6DSOX INT1.
  pin_mode(gpio::kB, 6, 2, 4, true, 1);
  pin_mode(gpio::kB, 7, 2, 4, true, 1);
  pin_mode(gpio::kA, 9, 2, 7, false, 0);
  pin_mode(gpio::kA, 10, 2, 7, false, 1);
  pin_mode(gpio::kB, 0, 0, 0, false, 2);
  return hal::Status::Ok;
}

void SysTickClock::start() {
  wr(hal::cm::scs::kSysTickRvr, kTicksPerMs - 1u);
  wr(hal::cm::scs::kSysTickCvr, 0);
  wr(hal::cm::scs::kSysTickCsr, 0x7u);  // processor clock, interrupt, enable
  hal::cm::enable_irq();
}

std::int64_t SysTickClock::now_us() {
  constexpr std::uint32_t kIcsr = 0xE000ED04u;  // SCB ICSR: PENDSTSET b26
  for (;;) {
    std::uint32_t ms = g_ms;
    std::uint32_t v = rd(hal::cm::scs::kSysTickCvr);
    const bool wrapped = (rd(kIcsr) & (1u << 26)) != 0;
    if (ms != g_ms) continue;  // the SysTick interrupt ran in between: read again
    // Called with SysTick held off (from the EXTI interrupt, or with interrupts masked): a
    // reload that has not been counted yet is pending; count it, and take CVR after it.
    if (wrapped) {
      v = rd(hal::cm::scs::kSysTickCvr);
      ++ms;
    }
    const std::uint32_t sub = (kTicksPerMs - 1u - v) / (kSysClkHz / 1000000u);
    return static_cast<std::int64_t>(ms) * 1000 + static_cast<std::int64_t>(sub);
  }
}

void SysTickClock::sleep_us(std::uint32_t us) {
  const std::int64_t end = now_us() + us + 1;
  while (now_us() < end) {
  }
}

void ExtiDataReady::init() {
  g_drdy = this;
  hal::cm::modify(syscfg::kExticr1, 0xFu, 0x1u);  // EXTI0 ← port B
  hal::cm::set_bits(exti::kRtsr, 1u);
  hal::cm::clear_bits(exti::kFtsr, 1u);
  wr(exti::kPr, 1u);
  hal::cm::set_bits(exti::kImr, 1u);
  hal::cm::nvic_enable(irq::kExti0);
}

void ExtiDataReady::on_edge() {
  last_t_ = clock_.now_us();
  pending_ = pending_ + 1;
}

hal::Status ExtiDataReady::wait(std::uint32_t timeout_us, std::int64_t& edge_t_us, std::uint32_t& missed) {
  const std::int64_t deadline = clock_.now_us() + timeout_us;
  for (;;) {
    // The check and the sleep under PRIMASK: an edge that comes after the check cannot run
    // its handler before WFI (which would then sleep until the next SysTick, up to 1 ms
    // late). WFI wakes on a pending interrupt even while PRIMASK masks it (ARMv7-M: a
    // masked pending interrupt is a WFI wake-up event); the handler runs at enable_irq().
    hal::cm::disable_irq();
    const std::uint32_t n = pending_;
    if (n > 0) {
      pending_ = 0;
      edge_t_us = last_t_;
      hal::cm::enable_irq();
      missed = n - 1;
      return hal::Status::Ok;
    }
    if (clock_.now_us() >= deadline) {
      hal::cm::enable_irq();
      missed = 0;
      return hal::Status::Timeout;
    }
    hal::cm::wait_for_interrupt();  // an EXTI0 edge, or SysTick every ms at the latest
    hal::cm::enable_irq();
  }
}

hal::Status Iwdg::start() {
  wr(iwdg::kKr, iwdg::kKeyStart);   // starts the LSI and the counter (at the reset reload)
  wr(iwdg::kKr, iwdg::kKeyUnlock);  // PR and RLR writable
  wr(iwdg::kPr, kPrescalerCode);
  wr(iwdg::kRlr, kReload);
  // The new values cross into the LSI domain: wait (bounded) until both are taken.
  bool taken = false;
  for (std::uint32_t i = 0; i < kUpdatePolls && !taken; ++i) taken = (rd(iwdg::kSr) & 3u) == 0;
  wr(iwdg::kKr, iwdg::kKeyReload);
  return taken ? hal::Status::Ok : hal::Status::Timeout;
}

void Iwdg::kick() { wr(iwdg::kKr, iwdg::kKeyReload); }

}  // namespace f411

// A fault on the board: reset (SCB AIRCR SYSRESETREQ); main returning: the same.
extern "C" void marg_board_fault(std::uint32_t) {
  wr(hal::cm::scs::kScbAircr, (0x05FAu << 16) | (1u << 2));
  for (;;) {
  }
}
extern "C" void marg_board_exit(int) { marg_board_fault(0); }
