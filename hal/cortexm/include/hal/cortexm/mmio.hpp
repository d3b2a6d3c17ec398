// Memory-mapped register access for the Cortex-M backends: a register is an address, read and
// written as a volatile 32-bit word. No struct overlays: every offset is spelled out beside
// the reference manual's register name, so a reader can check it against the table.
// Every access of the board code goes through rd/wr (and the helpers built on them) and the
// interrupt mask through disable_irq/enable_irq/wait_for_interrupt: with MARG_CM_HOST_MODEL
// (host tests only, tests/board) they go to register-level models of the peripherals instead
// (sim/f411), so the same board sources run on the host against those models.
#pragma once

#include <cstdint>

#if defined(MARG_CM_HOST_MODEL)
namespace hal::cm::host {
// Implemented by the model of the MCU (sim/f411/src/machine.cpp).
[[nodiscard]] std::uint32_t read32(std::uintptr_t addr);
void write32(std::uintptr_t addr, std::uint32_t v);
void cpsid();
void cpsie();
void wfi();
}  // namespace hal::cm::host
#endif

namespace hal::cm {

/// A register's address (32 bits on the MCU; on the host a flash word may be a host address).
using Addr = std::uintptr_t;
#if !defined(MARG_CM_HOST_MODEL)
[[nodiscard]] inline volatile std::uint32_t& reg32(Addr addr) {
  return *reinterpret_cast<volatile std::uint32_t*>(addr);  // NOLINT(performance-no-int-to-ptr)
}
[[nodiscard]] inline std::uint32_t rd(Addr addr) { return reg32(addr); }
inline void wr(Addr addr, std::uint32_t v) { reg32(addr) = v; }
#else
[[nodiscard]] inline std::uint32_t rd(Addr addr) { return host::read32(addr); }
inline void wr(Addr addr, std::uint32_t v) { host::write32(addr, v); }
#endif
inline void set_bits(Addr addr, std::uint32_t m) { wr(addr, rd(addr) | m); }
inline void clear_bits(Addr addr, std::uint32_t m) { wr(addr, rd(addr) & ~m); }
/// Read-modify-write of a field: clear `mask`, set `value & mask`.
inline void modify(Addr addr, std::uint32_t mask, std::uint32_t value) {
  wr(addr, (rd(addr) & ~mask) | (value & mask));
}

// ARMv6-M / ARMv7-M System Control Space (the same on every Cortex-M here).
namespace scs {
constexpr std::uint32_t kSysTickCsr = 0xE000E010u;   ///< SYST_CSR: ENABLE b0, TICKINT b1, CLKSOURCE b2, COUNTFLAG b16
constexpr std::uint32_t kSysTickRvr = 0xE000E014u;   ///< SYST_RVR: reload, 24 bits
constexpr std::uint32_t kSysTickCvr = 0xE000E018u;   ///< SYST_CVR: current value, write clears
constexpr std::uint32_t kNvicIser0 = 0xE000E100u;    ///< NVIC_ISER0..: set-enable, one bit per IRQ
constexpr std::uint32_t kNvicIcpr0 = 0xE000E280u;    ///< NVIC_ICPR0..: clear-pending
constexpr std::uint32_t kScbVtor = 0xE000ED08u;      ///< vector table offset (not on ARMv6-M)
constexpr std::uint32_t kScbAircr = 0xE000ED0Cu;     ///< AIRCR: VECTKEY 0x05FA << 16, SYSRESETREQ b2
constexpr std::uint32_t kScbCpacr = 0xE000ED88u;     ///< CPACR: CP10/CP11 full access = 0xF << 20
}  // namespace scs

inline void nvic_enable(unsigned irq) { wr(scs::kNvicIser0 + 4u * (irq / 32u), 1u << (irq % 32u)); }

#if !defined(MARG_CM_HOST_MODEL)
inline void disable_irq() { __asm volatile("cpsid i" ::: "memory"); }
inline void enable_irq() { __asm volatile("cpsie i" ::: "memory"); }
inline void wait_for_interrupt() { __asm volatile("wfi" ::: "memory"); }
#else
inline void disable_irq() { host::cpsid(); }
inline void enable_irq() { host::cpsie(); }
inline void wait_for_interrupt() { host::wfi(); }
#endif

}  // namespace hal::cm
