// marg-recv's Bluetooth LE input: a GATT central through BlueZ's D-Bus API (org.bluez on the
// system bus), with libsystemd's sd-bus. Scans for the node's BLE-UART bridge by name or
// address, connects, finds the Nordic UART Service or the HM-10 service by UUID, takes the
// notify and write characteristics by their properties, subscribes, hands the notified
// bytes to the caller (the stream decoder reassembles frames across notifications), sends
// downlink bytes by write-without-response, and reconnects after a loss. Every step has a
// timeout; everything is counted. Non-blocking: it lives in marg-recv's poll loop.
#pragma once

#include <poll.h>

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <list>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "hal/span.hpp"

struct sd_bus;
struct sd_bus_message;
struct sd_bus_slot;

namespace marg_recv {

struct BleObjects;

// ---- Pure parts (unit-tested without a bus) ----

/// Full lower-case 128-bit form of a UUID ("FFE0" → "0000ffe0-0000-1000-8000-00805f9b34fb").
[[nodiscard]] std::string normalize_uuid(const std::string& uuid);

/// A device object as BlueZ shows it (org.bluez.Device1).
struct BleDevice {
  std::string path, address, name, alias, adapter;
  bool connected = false;
  bool services_resolved = false;
};
/// NAME_OR_ADDRESS matches the address (any case) or the Name or Alias exactly.
[[nodiscard]] bool ble_device_matches(const std::string& target, const BleDevice& d);

struct GattServiceInfo {
  std::string path, uuid, device;
};
struct GattCharInfo {
  std::string path, uuid, service;
  std::vector<std::string> flags;  ///< BlueZ's Flags: "notify", "write-without-response", ...
  std::uint16_t mtu = 0;           ///< BlueZ ≥ 5.62 "MTU" (ATT MTU); 0 when not shown
};
/// What the link uses on one device.
struct GattPick {
  std::string profile;       ///< "NUS" (Nordic UART Service) or "HM-10"
  std::string service;
  std::string notify_char;   ///< notify (or indicate) characteristic
  std::string write_char;    ///< empty: the bridge offers no writable characteristic
  bool write_with_response = false;  ///< no write-without-response: "request" writes instead
  std::size_t write_chunk = 20;      ///< bytes per write (ATT MTU − 3; 20 by default)
};
/// Picks the service (Nordic UART first, then HM-10) under device_path and, inside it, the
/// notify and write characteristics among the profile's UUIDs by their Flags (the names
/// "RX"/"TX" are swapped by vendors; the properties are not). false + why when none fits.
[[nodiscard]] bool pick_gatt(const std::string& device_path, const std::vector<GattServiceInfo>& services,
                             const std::vector<GattCharInfo>& chars, GattPick& pick, std::string& why);

/// "01 02 0a", "01020A", "01:02:0a" → bytes; false on an odd digit count or a non-hex char.
[[nodiscard]] bool parse_hex(const std::string& s, std::vector<std::uint8_t>& out);

// ---- The link ----

struct BleOptions {
  std::string target;       ///< NAME_OR_ADDRESS
  std::string adapter;      ///< "hci0" or an object path; empty: the first adapter
  double timeout_s = 10.0;  ///< to find + connect + subscribe (each attempt round), and per D-Bus call
  double retry_s = 1.0;     ///< pause before a new attempt after a failure or a loss
  bool keep_trying = false; ///< after a loss, never give up (marg-recv --keep-open)
};

struct BleCounters {
  std::uint64_t notifications = 0;  ///< Value changes of the notify characteristic
  std::uint64_t bytes = 0;          ///< bytes in them
  std::uint64_t connects = 0;       ///< subscriptions that came up
  std::uint64_t reconnects = 0;     ///< of those, after a loss
  std::uint64_t disconnects = 0;    ///< losses while streaming
  std::uint64_t attempts_failed = 0;  ///< connect / resolve / subscribe attempts that failed
  std::uint64_t writes = 0;         ///< WriteValue calls that succeeded
  std::uint64_t write_bytes = 0;
  std::uint64_t write_errors = 0;   ///< WriteValue calls that failed (the chunk is dropped, counted)
  std::uint64_t write_queued = 0;   ///< bytes still waiting to be written
};

class BleLink {
 public:
  using OnBytes = std::function<void(hal::ConstBytes)>;
  enum class State : std::uint8_t { Idle, Looking, Scanning, Connecting, Resolving, Subscribing, Streaming, Waiting, Ended, Failed };

  explicit BleLink(BleOptions o);
  ~BleLink();
  BleLink(const BleLink&) = delete;
  BleLink& operator=(const BleLink&) = delete;

  /// Opens the system bus (DBUS_SYSTEM_BUS_ADDRESS if set) and starts looking for the device.
  bool open(std::string& err);
  /// Adds the bus descriptor; lowers timeout_ms to the next deadline of the link.
  void fill(std::vector<pollfd>& fds, int& timeout_ms) const;
  /// Processes what the bus has (call every loop turn, whatever poll said) and the timers.
  void handle(const OnBytes& on_bytes);
  /// Queues downlink bytes (written once streaming, in write_chunk pieces, in order).
  void send(const std::vector<std::uint8_t>& bytes);
  /// Writes what is still queued, stops notifications and disconnects (bounded waits), then
  /// closes the bus; notifications that arrive meanwhile still go to on_bytes.
  void close(const OnBytes& on_bytes);

  [[nodiscard]] State state() const { return state_; }
  /// Gave up (Failed: never streamed; Ended: lost and did not come back in time).
  [[nodiscard]] bool ended() const { return state_ == State::Ended || state_ == State::Failed; }
  [[nodiscard]] bool failed() const { return state_ == State::Failed; }
  [[nodiscard]] bool streaming() const { return state_ == State::Streaming; }
  [[nodiscard]] const std::string& error() const { return error_; }
  [[nodiscard]] const BleCounters& counters() const { return c_; }
  [[nodiscard]] const GattPick& pick() const { return pick_; }
  [[nodiscard]] const std::string& device_path() const { return device_path_; }
  /// Progress lines for stderr (taken once).
  [[nodiscard]] std::vector<std::string> take_log();

  /// For sd-bus's C callbacks (not for callers).
  struct Pending;
  int on_reply(Pending* p, sd_bus_message* m);
  int on_signal(sd_bus_message* m);

 private:
  using Clock = std::chrono::steady_clock;
  using Done = std::function<void(sd_bus_message* reply, const std::string& err)>;
  /// One asynchronous method call on org.bluez; fill(m) appends the arguments.
  bool call(const std::string& path, const char* iface, const char* member,
            const std::function<int(sd_bus_message*)>& fill, Done done);
  void log(const std::string& s) { log_.push_back(s); }
  void begin_attempt();
  void refresh();  ///< GetManagedObjects → on_objects
  void on_objects(sd_bus_message* reply);
  void advance(const BleObjects& ob);
  void connect_device();
  void subscribe();
  void lost(const std::string& why);
  void attempt_failed(const std::string& why);
  void fail(const std::string& why);
  void pump_writes();
  void on_timers();

  BleOptions o_;
  sd_bus* bus_ = nullptr;
  sd_bus_slot* match_ = nullptr;
  sd_bus_slot* removed_match_ = nullptr;
  State state_ = State::Idle;
  std::string error_;
  BleCounters c_;
  GattPick pick_;
  std::string adapter_path_, device_path_;
  bool discovering_ = false;
  bool ever_streamed_ = false;
  bool refresh_pending_ = false;
  std::uint64_t gen_ = 0;  ///< attempt number: replies of an older attempt are ignored
  Clock::time_point deadline_{};   ///< of the current attempt round
  Clock::time_point next_poll_{};  ///< next GetManagedObjects while scanning / resolving
  Clock::time_point retry_at_{};
  std::list<std::unique_ptr<Pending>> pending_;
  std::vector<sd_bus_slot*> finished_slots_;
  const OnBytes* on_bytes_ = nullptr;
  std::deque<std::vector<std::uint8_t>> writes_;
  bool write_in_flight_ = false;
  std::vector<std::string> log_;
};

[[nodiscard]] const char* to_string(BleLink::State s);

}  // namespace marg_recv
