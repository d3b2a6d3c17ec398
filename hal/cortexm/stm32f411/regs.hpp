// STM32F411xC/E register addresses and bits used by the Black Pill backend, transcribed from
// RM0383 (STM32F411xC/E reference manual): memory map (2.3, table 1) and each peripheral's
// register map. Only what this backend touches; offsets beside the manual's register names.
#pragma once

#include <cstdint>

namespace f411 {

// --- RCC (RM0383 6.3) ---------------------------------------------------------------------
namespace rcc {
constexpr std::uint32_t kBase = 0x40023800u;
constexpr std::uint32_t kCr = kBase + 0x00u;       ///< HSION b0, HSIRDY b1, HSEON b16, HSERDY b17, PLLON b24, PLLRDY b25
constexpr std::uint32_t kPllCfgr = kBase + 0x04u;  ///< PLLM[5:0], PLLN[14:6], PLLP[17:16], PLLSRC b22, PLLQ[27:24]
constexpr std::uint32_t kCfgr = kBase + 0x08u;     ///< SW[1:0], SWS[3:2], HPRE[7:4], PPRE1[12:10], PPRE2[15:13]
constexpr std::uint32_t kApb1Rstr = kBase + 0x20u; ///< I2C1RST b21
constexpr std::uint32_t kAhb1Enr = kBase + 0x30u;  ///< GPIOAEN b0, GPIOBEN b1, GPIOCEN b2
constexpr std::uint32_t kApb1Enr = kBase + 0x40u;  ///< I2C1EN b21, PWREN b28
constexpr std::uint32_t kApb2Enr = kBase + 0x44u;  ///< USART1EN b4, SYSCFGEN b14
}  // namespace rcc

// --- FLASH interface (RM0383 3.8) ---------------------------------------------------------
namespace flash {
constexpr std::uint32_t kBase = 0x40023C00u;
constexpr std::uint32_t kAcr = kBase + 0x00u;   ///< LATENCY[3:0], PRFTEN b8, ICEN b9, DCEN b10, ICRST b11, DCRST b12
constexpr std::uint32_t kKeyr = kBase + 0x04u;
constexpr std::uint32_t kSr = kBase + 0x0Cu;    ///< EOP b0, OPERR b1, WRPERR b4, PGAERR b5, PGPERR b6, PGSERR b7, RDERR b8, BSY b16
constexpr std::uint32_t kCr = kBase + 0x10u;    ///< PG b0, SER b1, MER b2, SNB[6:3], PSIZE[9:8], STRT b16, LOCK b31
constexpr std::uint32_t kKey1 = 0x45670123u;    ///< FLASH_KEYR unlock sequence (RM0383 3.5.1)
constexpr std::uint32_t kKey2 = 0xCDEF89ABu;
constexpr std::uint32_t kSrBsy = 1u << 16;
constexpr std::uint32_t kSrErrors = (1u << 1) | (1u << 4) | (1u << 5) | (1u << 6) | (1u << 7) | (1u << 8);
constexpr std::uint32_t kCrPg = 1u << 0;
constexpr std::uint32_t kCrSer = 1u << 1;
constexpr std::uint32_t kCrSnbShift = 3;
constexpr std::uint32_t kCrPsizeX32 = 2u << 8;  ///< 32-bit parallelism: 2.7-3.6 V supply
constexpr std::uint32_t kCrStrt = 1u << 16;
constexpr std::uint32_t kCrLock = 1u << 31;
}  // namespace flash

// --- GPIO (RM0383 8.4) --------------------------------------------------------------------
namespace gpio {
constexpr std::uint32_t kA = 0x40020000u;
constexpr std::uint32_t kB = 0x40020400u;
constexpr std::uint32_t kC = 0x40020800u;
constexpr std::uint32_t kModer = 0x00u;    ///< 2 bits per pin: 00 input, 01 output, 10 AF, 11 analog
constexpr std::uint32_t kOtyper = 0x04u;   ///< 1 = open-drain
constexpr std::uint32_t kOspeedr = 0x08u;  ///< 2 bits per pin
constexpr std::uint32_t kPupdr = 0x0Cu;    ///< 2 bits per pin: 01 pull-up, 10 pull-down
constexpr std::uint32_t kIdr = 0x10u;
constexpr std::uint32_t kBsrr = 0x18u;
constexpr std::uint32_t kAfrl = 0x20u;     ///< 4 bits per pin, pins 0-7
constexpr std::uint32_t kAfrh = 0x24u;     ///< pins 8-15
}  // namespace gpio

// --- SYSCFG / EXTI (RM0383 7.2, 10.3) -------------------------------------------------------
namespace syscfg {
constexpr std::uint32_t kBase = 0x40013800u;
constexpr std::uint32_t kExticr1 = kBase + 0x08u;  ///< EXTI0..3 source port, 4 bits each (0 PA, 1 PB, 2 PC)
}  // namespace syscfg
namespace exti {
constexpr std::uint32_t kBase = 0x40013C00u;
constexpr std::uint32_t kImr = kBase + 0x00u;
constexpr std::uint32_t kRtsr = kBase + 0x08u;
constexpr std::uint32_t kFtsr = kBase + 0x0Cu;
constexpr std::uint32_t kPr = kBase + 0x14u;  ///< pending, write 1 to clear
}  // namespace exti
/// Interrupt positions in the vector table (RM0383 10.2, table 37).
namespace irq {
constexpr unsigned kExti0 = 6;
constexpr unsigned kI2c1Ev = 31;
constexpr unsigned kI2c1Er = 32;
constexpr unsigned kUsart1 = 37;
constexpr unsigned kCount = 86;  ///< positions 0..85 (SPI5 = 85)
}  // namespace irq

// --- I2C (RM0383 18.6) --------------------------------------------------------------------
namespace i2c {
constexpr std::uint32_t kI2c1 = 0x40005400u;
constexpr std::uint32_t kCr1 = 0x00u;    ///< PE b0, START b8, STOP b9, ACK b10, POS b11, SWRST b15
constexpr std::uint32_t kCr2 = 0x04u;    ///< FREQ[5:0] = APB1 clock in MHz (2..50)
constexpr std::uint32_t kDr = 0x10u;
constexpr std::uint32_t kSr1 = 0x14u;    ///< SB b0, ADDR b1, BTF b2, RXNE b6, TXE b7, BERR b8, ARLO b9, AF b10, OVR b11, TIMEOUT b14
constexpr std::uint32_t kSr2 = 0x18u;    ///< MSL b0, BUSY b1
constexpr std::uint32_t kCcr = 0x1Cu;    ///< CCR[11:0], DUTY b14, F/S b15
constexpr std::uint32_t kTrise = 0x20u;  ///< TRISE[5:0]
constexpr std::uint32_t kCr1Pe = 1u << 0, kCr1Start = 1u << 8, kCr1Stop = 1u << 9, kCr1Ack = 1u << 10,
                        kCr1Pos = 1u << 11, kCr1Swrst = 1u << 15;
constexpr std::uint32_t kSr1Sb = 1u << 0, kSr1Addr = 1u << 1, kSr1Btf = 1u << 2, kSr1Rxne = 1u << 6,
                        kSr1Txe = 1u << 7, kSr1Berr = 1u << 8, kSr1Arlo = 1u << 9, kSr1Af = 1u << 10,
                        kSr1Ovr = 1u << 11;
constexpr std::uint32_t kSr2Busy = 1u << 1;
constexpr std::uint32_t kCcrFast = 1u << 15;
}  // namespace i2c

// --- USART (RM0383 19.6) ------------------------------------------------------------------
namespace usart {
constexpr std::uint32_t kUsart1 = 0x40011000u;
constexpr std::uint32_t kSr = 0x00u;   ///< TC b6, TXE b7
constexpr std::uint32_t kDr = 0x04u;
constexpr std::uint32_t kBrr = 0x08u;  ///< DIV_Mantissa[15:4], DIV_Fraction[3:0] (oversampling 16)
constexpr std::uint32_t kCr1 = 0x0Cu;  ///< RE b2, TE b3, RXNEIE b5, UE b13
constexpr std::uint32_t kSrTxe = 1u << 7;
constexpr std::uint32_t kSrRxne = 1u << 5;  ///< RXNE: a byte in DR
constexpr std::uint32_t kSrOre = 1u << 3;   ///< ORE: a byte was lost (cleared by reading SR then DR)
constexpr std::uint32_t kCr1Rxneie = 1u << 5;
constexpr std::uint32_t kSrTc = 1u << 6;
}  // namespace usart

}  // namespace f411
