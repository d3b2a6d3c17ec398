// The command channel (docs/protocol.md, section 11): host → node command frames and
// node → host reply frames on the same link as the stream, with the stream's COBS + CRC-16
// framing and their own type byte; and the text form, one line per command, for a plain
// serial monitor. Everything here is a pure function over bytes (no I/O, no heap, fixed
// buffers), so the node, the host tools, the tests and the fuzzer share one parser.
//
//   command frame: COBS( 0x10 | 0x00 | req_id u16 | text ... | CRC ) 0x00
//   reply frame:   COBS( 0x11 | node_id | req_id u16 | reason u8 | text ... | CRC ) 0x00
//   text command:  [req_id ' '] text '\n'          (e.g. "7 cal mag start")
//   text reply:    "ok <req_id> <text>\n"  |  "nack <req_id> <reason> <text>\n"
// The command's text is the same in both forms: one parser (parse_command), one reply text.
#pragma once

#include <cstddef>
#include <cstdint>

#include "hal/span.hpp"
#include "proto/cobs.hpp"

namespace proto {

/// Byte 0 of a decoded frame: the stream's samples carry their version (1) there.
namespace ftype {
constexpr std::uint8_t kCommand = 0x10;  ///< host → node
constexpr std::uint8_t kReply = 0x11;    ///< node → host
}  // namespace ftype

constexpr std::size_t kCommandHeader = 4;   ///< type, 0, req_id
constexpr std::size_t kReplyHeader = 5;     ///< type, node_id, req_id, reason
constexpr std::size_t kMaxCommandText = 160; ///< longest command text (frame or line)
constexpr std::size_t kMaxReplyText = 240;  ///< longest reply text (one COBS block)
/// Longest command frame on the wire (COBS, delimiter included).
constexpr std::size_t kMaxCommandWire = cobs_max_encoded(kCommandHeader + kMaxCommandText + 2) + 1;
constexpr std::size_t kMaxReplyWire = cobs_max_encoded(kReplyHeader + kMaxReplyText + 2) + 1;
static_assert(kReplyHeader + kMaxReplyText + 2 <= 253, "a reply must stay one COBS block");
static_assert(kMaxReplyWire <= 256, "docs/protocol.md states the longest reply");

/// Why a command was refused (0: acknowledged). The numbers are on the wire.
enum class Reason : std::uint8_t {
  Ok = 0,
  UnknownCommand = 1,  ///< first word(s) name no command
  BadCrc = 2,          ///< command frame whose CRC failed
  BadLength = 3,       ///< frame too short or too long, line too long
  BadFrame = 4,        ///< not a command frame: bad COBS, wrong type byte
  BadArgs = 5,         ///< wrong number or form of arguments
  OutOfRange = 6,      ///< a value outside its range
  Busy = 7,            ///< a calibration runs: only its own commands, info and counters
  Unavailable = 8,     ///< nothing to act on (no storage, no result to store, no magnetometer)
  Failed = 9,          ///< tried and failed (storage write, a fit refused); the text says why
};
constexpr std::size_t kReasonCount = 10;
[[nodiscard]] const char* reason_name(Reason r);
/// Inverse of reason_name; false for an unknown name.
[[nodiscard]] bool reason_from_name(const char* s, std::size_t n, Reason& r);

/// What a command asks for (the text form's words; docs/protocol.md lists them).
enum class Op : std::uint8_t {
  Info, StreamOn, StreamOff, Decimate, RawOn, RawOff, BiasOn, BiasOff, NodeId,
  CalGyro, CalMagStart, CalMagStop, CalMagStatus, CalAccStart, CalAccStop,
  CalAccStatus, CalSet, CalStore, CalErase, CalLoad, TareHeading, TareQuat, TareReset, TimeSet,
  TimeGet, Counters, Reboot,
};
/// Canonical text of an op ("cal mag start"); the ack's text starts with it.
[[nodiscard]] const char* op_name(Op op);

/// What `cal set KEY ...` sets (values in the record's units; docs/protocol.md section 11).
enum class CalKey : std::uint8_t { GyroBias, AccOffset, AccScale, MagHard, MagSoft, ImuMount, MagMount };

struct Command {
  Op op = Op::Info;
  CalKey key = CalKey::GyroBias;    ///< cal set
  float v[9] = {};                  ///< cal set values (3 or 9, row-major)
  std::uint32_t u = 0;              ///< decimate N, id N, cal gyro duration (ms)
  std::int64_t t_us = 0;            ///< time set
  float q[4] = {1.0f, 0.0f, 0.0f, 0.0f};  ///< tare w x y z (normalised)
};

/// Parses one command text (no line end, no request id). Ok, UnknownCommand, BadArgs or
/// OutOfRange; on anything but Ok, out is unspecified.
[[nodiscard]] Reason parse_command(const char* text, std::size_t n, Command& out);

// ---- frames ----

/// A command frame on the wire (COBS + delimiter) into out; 0 when text is too long or
/// out too small (kMaxCommandWire is always enough).
[[nodiscard]] std::size_t encode_command(std::uint16_t req_id, const char* text, std::size_t n,
                                         hal::Bytes out);

struct Reply {
  std::uint8_t node_id = 0;
  std::uint16_t req_id = 0;
  Reason reason = Reason::Ok;
  char text[kMaxReplyText + 1] = {};  ///< NUL-terminated
  std::size_t len = 0;
};

/// A reply frame on the wire into out (text cut at kMaxReplyText); 0 when out is too small.
[[nodiscard]] std::size_t encode_reply(const Reply& r, hal::Bytes out);
/// A decoded frame (COBS removed, CRC included) as a reply: false unless the CRC is good,
/// byte 0 is ftype::kReply and the length fits.
[[nodiscard]] bool parse_reply(hal::ConstBytes frame, Reply& out);

/// The text form of a reply, '\n' included, into out (NUL-terminated); returns its length.
std::size_t format_reply_line(const Reply& r, char* out, std::size_t cap);
/// Parses "ok ID TEXT" / "nack ID REASON TEXT" (no line end); false when it is no reply.
[[nodiscard]] bool parse_reply_line(const char* line, std::size_t n, Reply& out);

// ---- the node's downlink reader ----

/// One byte at a time, a downlink (command frames and text lines, mixed, in any chunking)
/// into events. A frame ends at 0x00; a line ends at '\n' or '\r' when every byte before it
/// is printable ASCII (a command frame starts with the COBS code 0x02, never printable, so
/// a '\n' inside a frame never ends it). Fixed buffer, at most kMaxCommandWire bytes kept.
class DownlinkReader {
 public:
  enum class Event : std::uint8_t {
    None,   ///< nothing complete yet
    Frame,  ///< a good command frame: req_id(), text()
    Line,   ///< a text line: req_id() (0 if none given), text()
    Bad,    ///< a bad frame or line: bad(), req_id() if it could be read (else 0)
  };
  Event push(std::uint8_t b);
  [[nodiscard]] std::uint16_t req_id() const { return req_id_; }
  [[nodiscard]] const char* text() const { return text_; }
  [[nodiscard]] std::size_t text_len() const { return text_len_; }
  [[nodiscard]] Reason bad() const { return bad_; }
  /// The bad chunk ended as a line ('\n'), not at a frame delimiter: answer it as a line.
  [[nodiscard]] bool bad_line() const { return bad_line_; }

 private:
  Event end_frame();
  Event end_line();
  void clear();

  std::uint8_t buf_[kMaxCommandWire] = {};
  std::size_t len_ = 0;
  bool overflow_ = false;
  bool printable_ = true;  ///< every byte so far is printable ASCII
  std::uint16_t req_id_ = 0;
  Reason bad_ = Reason::Ok;
  bool bad_line_ = false;
  char text_[kMaxCommandText + 1] = {};
  std::size_t text_len_ = 0;
};

}  // namespace proto
