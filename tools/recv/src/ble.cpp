// BLE central over BlueZ's D-Bus API: see ble.hpp. BlueZ's objects (doc/org.bluez.*.rst):
// /org/bluez/hciN (Adapter1: SetDiscoveryFilter, StartDiscovery, StopDiscovery, Powered),
// …/dev_XX_XX_XX_XX_XX_XX (Device1: Connect, Disconnect, Connected, ServicesResolved),
// …/serviceXXXX (GattService1: UUID, Device), …/charYYYY (GattCharacteristic1: UUID, Service,
// Flags, MTU, StartNotify, StopNotify, WriteValue(ay, a{sv} {"type": "command"}), and the
// notified bytes as PropertiesChanged of "Value"). All calls are asynchronous with a timeout.
#include "marg_recv/ble.hpp"

#include <systemd/sd-bus.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <ctime>

namespace marg_recv {

/// What GetManagedObjects told about adapters, devices and GATT objects.
struct BleObjects {
  struct Adapter {
    std::string path;
    bool powered = false;
  };
  std::vector<Adapter> adapters;
  std::vector<BleDevice> devices;
  std::vector<GattServiceInfo> services;
  std::vector<GattCharInfo> chars;
};

namespace {

using Objects = BleObjects;

constexpr const char* kBluez = "org.bluez";
constexpr const char* kAdapter = "org.bluez.Adapter1";
constexpr const char* kDevice = "org.bluez.Device1";
constexpr const char* kService = "org.bluez.GattService1";
constexpr const char* kChar = "org.bluez.GattCharacteristic1";
constexpr const char* kProps = "org.freedesktop.DBus.Properties";
constexpr const char* kObjMgr = "org.freedesktop.DBus.ObjectManager";

// The profiles, in the order they are tried.
struct Profile {
  const char* name;
  const char* service;
  const char* notify_uuid;  ///< the UUID the notify role has by the profile's definition
  const char* write_uuid;
};
constexpr Profile kProfiles[] = {
    {"NUS", "6e400001-b5a3-f393-e0a9-e50e24dcca9e", "6e400003-b5a3-f393-e0a9-e50e24dcca9e",
     "6e400002-b5a3-f393-e0a9-e50e24dcca9e"},
    {"HM-10", "0000ffe0-0000-1000-8000-00805f9b34fb", "0000ffe1-0000-1000-8000-00805f9b34fb",
     "0000ffe1-0000-1000-8000-00805f9b34fb"},
};

bool has_flag(const GattCharInfo& c, const char* f) {
  return std::find(c.flags.begin(), c.flags.end(), f) != c.flags.end();
}

std::string lower(std::string s) {
  for (char& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return s;
}

bool starts_with(const std::string& s, const std::string& prefix) {
  return s.size() >= prefix.size() && s.compare(0, prefix.size(), prefix) == 0;
}

// ---- Reading BlueZ's property dictionaries ----

struct Value {
  std::string str;  ///< s or o
  bool b = false;
  std::uint64_t u = 0;
  std::vector<std::string> strv;
  std::vector<std::uint8_t> bytes;
};
using PropMap = std::map<std::string, Value>;

/// Reads one variant (the message is at it). Unknown types are skipped.
int read_variant(sd_bus_message* m, Value& v) {
  char type = 0;
  const char* contents = nullptr;
  int r = sd_bus_message_peek_type(m, &type, &contents);
  if (r < 0) return r;
  r = sd_bus_message_enter_container(m, SD_BUS_TYPE_VARIANT, contents);
  if (r < 0) return r;
  const std::string sig = contents;
  if (sig == "s" || sig == "o") {
    const char* s = nullptr;
    r = sd_bus_message_read_basic(m, sig[0], &s);
    if (r >= 0 && s != nullptr) v.str = s;
  } else if (sig == "b") {
    int b = 0;
    r = sd_bus_message_read_basic(m, 'b', &b);
    v.b = b != 0;
  } else if (sig == "q") {
    std::uint16_t q = 0;
    r = sd_bus_message_read_basic(m, 'q', &q);
    v.u = q;
  } else if (sig == "as") {
    char** strv = nullptr;
    r = sd_bus_message_read_strv(m, &strv);
    if (r >= 0 && strv != nullptr) {
      for (char** p = strv; *p != nullptr; ++p) {
        v.strv.emplace_back(*p);
        std::free(*p);
      }
      std::free(strv);
    }
  } else if (sig == "ay") {
    const void* data = nullptr;
    std::size_t n = 0;
    r = sd_bus_message_read_array(m, 'y', &data, &n);
    if (r >= 0 && n > 0) v.bytes.assign(static_cast<const std::uint8_t*>(data), static_cast<const std::uint8_t*>(data) + n);
  } else {
    r = sd_bus_message_skip(m, contents);
  }
  if (r < 0) return r;
  return sd_bus_message_exit_container(m);
}

/// Reads a{sv}.
int read_props(sd_bus_message* m, PropMap& props) {
  int r = sd_bus_message_enter_container(m, SD_BUS_TYPE_ARRAY, "{sv}");
  if (r < 0) return r;
  while ((r = sd_bus_message_enter_container(m, SD_BUS_TYPE_DICT_ENTRY, "sv")) > 0) {
    const char* key = nullptr;
    r = sd_bus_message_read_basic(m, 's', &key);
    if (r < 0) return r;
    r = read_variant(m, props[key]);
    if (r < 0) return r;
    r = sd_bus_message_exit_container(m);
    if (r < 0) return r;
  }
  if (r < 0) return r;
  return sd_bus_message_exit_container(m);
}

/// Reads GetManagedObjects' a{oa{sa{sv}}}.
int read_objects(sd_bus_message* m, Objects& out) {
  int r = sd_bus_message_enter_container(m, SD_BUS_TYPE_ARRAY, "{oa{sa{sv}}}");
  if (r < 0) return r;
  while ((r = sd_bus_message_enter_container(m, SD_BUS_TYPE_DICT_ENTRY, "oa{sa{sv}}")) > 0) {
    const char* path = nullptr;
    if ((r = sd_bus_message_read_basic(m, 'o', &path)) < 0) return r;
    if ((r = sd_bus_message_enter_container(m, SD_BUS_TYPE_ARRAY, "{sa{sv}}")) < 0) return r;
    while ((r = sd_bus_message_enter_container(m, SD_BUS_TYPE_DICT_ENTRY, "sa{sv}")) > 0) {
      const char* iface = nullptr;
      if ((r = sd_bus_message_read_basic(m, 's', &iface)) < 0) return r;
      PropMap p;
      if ((r = read_props(m, p)) < 0) return r;
      const std::string i = iface;
      if (i == kAdapter) {
        out.adapters.push_back({path, p["Powered"].b});
      } else if (i == kDevice) {
        BleDevice d;
        d.path = path;
        d.address = p["Address"].str;
        d.name = p["Name"].str;
        d.alias = p["Alias"].str;
        d.adapter = p["Adapter"].str;
        d.connected = p["Connected"].b;
        d.services_resolved = p["ServicesResolved"].b;
        out.devices.push_back(d);
      } else if (i == kService) {
        out.services.push_back({path, normalize_uuid(p["UUID"].str), p["Device"].str});
      } else if (i == kChar) {
        GattCharInfo c;
        c.path = path;
        c.uuid = normalize_uuid(p["UUID"].str);
        c.service = p["Service"].str;
        c.flags = p["Flags"].strv;
        c.mtu = static_cast<std::uint16_t>(p["MTU"].u);
        out.chars.push_back(c);
      }
      if ((r = sd_bus_message_exit_container(m)) < 0) return r;
    }
    if (r < 0) return r;
    if ((r = sd_bus_message_exit_container(m)) < 0) return r;  // a{sa{sv}}
    if ((r = sd_bus_message_exit_container(m)) < 0) return r;  // dict entry
  }
  if (r < 0) return r;
  return sd_bus_message_exit_container(m);
}

std::string seconds(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%g s", s);
  return b;
}

}  // namespace

// ---- Pure parts ----

std::string normalize_uuid(const std::string& uuid) {
  std::string u = lower(uuid);
  if (u.size() == 4) return "0000" + u + "-0000-1000-8000-00805f9b34fb";
  if (u.size() == 8) return u + "-0000-1000-8000-00805f9b34fb";
  return u;
}

bool ble_device_matches(const std::string& target, const BleDevice& d) {
  if (target.empty()) return false;
  if (!d.address.empty() && lower(target) == lower(d.address)) return true;
  return (!d.name.empty() && target == d.name) || (!d.alias.empty() && target == d.alias);
}

bool pick_gatt(const std::string& device_path, const std::vector<GattServiceInfo>& services,
               const std::vector<GattCharInfo>& chars, GattPick& pick, std::string& why) {
  std::vector<std::string> seen;
  for (const Profile& prof : kProfiles) {
    for (const GattServiceInfo& s : services) {
      if (s.uuid != prof.service) continue;
      if (!s.device.empty() ? s.device != device_path : !starts_with(s.path, device_path + "/")) continue;
      // The profile's characteristics in this service; the roles go by Flags, and where
      // two qualify the one whose UUID the profile gives that role wins.
      const GattCharInfo* notify = nullptr;
      const GattCharInfo* write = nullptr;
      bool write_nr = false;
      for (const GattCharInfo& c : chars) {
        if (c.service != s.path || (c.uuid != prof.notify_uuid && c.uuid != prof.write_uuid)) continue;
        if (has_flag(c, "notify") || has_flag(c, "indicate")) {
          if (notify == nullptr || c.uuid == prof.notify_uuid) notify = &c;
        }
        const bool nr = has_flag(c, "write-without-response");
        if (nr || has_flag(c, "write")) {
          const bool better = write == nullptr || (nr && !write_nr) || (nr == write_nr && c.uuid == prof.write_uuid);
          if (better) {
            write = &c;
            write_nr = nr;
          }
        }
      }
      if (notify == nullptr) {
        seen.push_back(std::string(prof.name) + " service " + s.path + " has no notify characteristic");
        continue;
      }
      pick = GattPick{};
      pick.profile = prof.name;
      pick.service = s.path;
      pick.notify_char = notify->path;
      if (write != nullptr) {
        pick.write_char = write->path;
        pick.write_with_response = !write_nr;
        if (write->mtu > 23) pick.write_chunk = std::min<std::size_t>(write->mtu - 3u, 512);
      }
      return true;
    }
  }
  why = seen.empty() ? "no Nordic UART Service (6E400001-…) or HM-10 (FFE0) service" : seen.front();
  return false;
}

bool parse_hex(const std::string& s, std::vector<std::uint8_t>& out) {
  out.clear();
  int hi = -1;
  for (const char ch : s) {
    if (ch == ' ' || ch == ':' || ch == ',' || ch == '\t') {
      if (hi >= 0) return false;  // a byte is two adjacent digits
      continue;
    }
    int v = -1;
    if (ch >= '0' && ch <= '9') v = ch - '0';
    else if (ch >= 'a' && ch <= 'f') v = ch - 'a' + 10;
    else if (ch >= 'A' && ch <= 'F') v = ch - 'A' + 10;
    if (v < 0) return false;
    if (hi < 0) {
      hi = v;
    } else {
      out.push_back(static_cast<std::uint8_t>(hi * 16 + v));
      hi = -1;
    }
  }
  return hi < 0;
}

const char* to_string(BleLink::State s) {
  switch (s) {
    case BleLink::State::Idle: return "idle";
    case BleLink::State::Looking: return "looking";
    case BleLink::State::Scanning: return "scanning";
    case BleLink::State::Connecting: return "connecting";
    case BleLink::State::Resolving: return "resolving services";
    case BleLink::State::Subscribing: return "subscribing";
    case BleLink::State::Streaming: return "streaming";
    case BleLink::State::Waiting: return "waiting to retry";
    case BleLink::State::Ended: return "ended";
    case BleLink::State::Failed: return "failed";
  }
  return "?";
}

// ---- The link ----

struct BleLink::Pending {
  BleLink* self = nullptr;
  sd_bus_slot* slot = nullptr;
  std::uint64_t gen = 0;
  Done done;
};

namespace {

int reply_trampoline(sd_bus_message* m, void* userdata, sd_bus_error* /*ret_error*/) {
  auto* p = static_cast<BleLink::Pending*>(userdata);
  return p->self->on_reply(p, m);
}

int signal_trampoline(sd_bus_message* m, void* userdata, sd_bus_error* /*ret_error*/) {
  return static_cast<BleLink*>(userdata)->on_signal(m);
}

}  // namespace

BleLink::BleLink(BleOptions o) : o_(std::move(o)) {}

BleLink::~BleLink() { close(nullptr); }

bool BleLink::open(std::string& err) {
  const int r = sd_bus_open_system(&bus_);
  if (r < 0) {
    err = std::string("ble: cannot open the system bus: ") + std::strerror(-r);
    bus_ = nullptr;
    return false;
  }
  // One match for every PropertiesChanged of BlueZ's objects (device state and notified
  // values) and one for removed objects; filtered by path in on_signal.
  // (No sender='org.bluez' in the rules: sd-bus matches a sender locally against the
  // unique name only; the paths are BlueZ's.)
  const std::string rule = "type='signal',interface='org.freedesktop.DBus.Properties',member='PropertiesChanged'";
  int m = sd_bus_add_match(bus_, &match_, rule.c_str(), signal_trampoline, this);
  if (m >= 0)
    m = sd_bus_add_match(bus_, &removed_match_,
                         "type='signal',interface='org.freedesktop.DBus.ObjectManager',member='InterfacesRemoved'",
                         signal_trampoline, this);
  if (m < 0) {
    err = std::string("ble: AddMatch on the system bus failed: ") + std::strerror(-m);
    return false;
  }
  deadline_ = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o_.timeout_s));
  begin_attempt();
  return true;
}

void BleLink::close(const OnBytes& on_bytes) {
  if (bus_ == nullptr) return;
  // Downlink bytes still queued or in flight go out first (bounded: 2 s), so that
  // --send-hex with --frames N does not lose its commands to the stop.
  const Clock::time_point drain_until = Clock::now() + std::chrono::seconds(2);
  while (state_ == State::Streaming && (write_in_flight_ || !writes_.empty()) && Clock::now() < drain_until) {
    handle(on_bytes);
    (void)sd_bus_wait(bus_, 50000);
  }
  // Bounded clean-up: stop notifying and disconnect so the bridge is free for the next central.
  const std::uint64_t usec = 2000000;
  auto sync_call = [&](const std::string& path, const char* iface, const char* member) {
    sd_bus_message* msg = nullptr;
    sd_bus_message* reply = nullptr;
    sd_bus_error e = SD_BUS_ERROR_NULL;
    if (sd_bus_message_new_method_call(bus_, &msg, kBluez, path.c_str(), iface, member) >= 0)
      (void)sd_bus_call(bus_, msg, usec, &e, &reply);
    sd_bus_error_free(&e);
    sd_bus_message_unref(reply);
    sd_bus_message_unref(msg);
  };
  if (state_ == State::Streaming && !pick_.notify_char.empty()) sync_call(pick_.notify_char, kChar, "StopNotify");
  if (state_ == State::Connecting || state_ == State::Resolving || state_ == State::Subscribing ||
      state_ == State::Streaming)
    sync_call(device_path_, kDevice, "Disconnect");
  if (discovering_ && !adapter_path_.empty()) sync_call(adapter_path_, kAdapter, "StopDiscovery");
  for (auto& p : pending_) sd_bus_slot_unref(p->slot);
  pending_.clear();
  for (sd_bus_slot* s : finished_slots_) sd_bus_slot_unref(s);
  finished_slots_.clear();
  sd_bus_slot_unref(match_);
  match_ = nullptr;
  sd_bus_slot_unref(removed_match_);
  removed_match_ = nullptr;
  sd_bus_flush_close_unref(bus_);
  bus_ = nullptr;
  if (!ended()) state_ = State::Ended;
}

std::vector<std::string> BleLink::take_log() {
  std::vector<std::string> l;
  l.swap(log_);
  return l;
}

bool BleLink::call(const std::string& path, const char* iface, const char* member,
                   const std::function<int(sd_bus_message*)>& fill, Done done) {
  sd_bus_message* msg = nullptr;
  int r = sd_bus_message_new_method_call(bus_, &msg, kBluez, path.c_str(), iface, member);
  if (r >= 0 && fill) r = fill(msg);
  auto p = std::make_unique<Pending>();
  p->self = this;
  p->gen = gen_;
  p->done = std::move(done);
  if (r >= 0) {
    const auto usec = static_cast<std::uint64_t>(o_.timeout_s * 1e6);
    r = sd_bus_call_async(bus_, &p->slot, msg, reply_trampoline, p.get(), usec);
  }
  sd_bus_message_unref(msg);
  if (r < 0) {
    p->done(nullptr, std::string(member) + ": " + std::strerror(-r));
    return false;
  }
  pending_.push_back(std::move(p));
  return true;
}

int BleLink::on_reply(Pending* p, sd_bus_message* m) {
  Done done = std::move(p->done);
  const bool current = p->gen == gen_;
  for (auto it = pending_.begin(); it != pending_.end(); ++it) {
    if (it->get() != p) continue;
    finished_slots_.push_back(p->slot);  // unref'd after sd_bus_process returns
    pending_.erase(it);
    break;
  }
  if (!current || !done) return 0;  // a reply to an attempt that was given up
  const sd_bus_error* e = sd_bus_message_get_error(m);
  if (e != nullptr) {
    std::string why = e->name != nullptr ? e->name : "error";
    if (e->message != nullptr) why += std::string(": ") + e->message;
    done(nullptr, why);
  } else {
    done(m, "");
  }
  return 0;
}

void BleLink::fill(std::vector<pollfd>& fds, int& timeout_ms) const {
  if (bus_ == nullptr) {
    fds.push_back({-1, 0, 0});
    return;
  }
  const int ev = sd_bus_get_events(bus_);
  fds.push_back({sd_bus_get_fd(bus_), static_cast<short>(ev > 0 ? ev : POLLIN), 0});
  std::uint64_t until = 0;  // CLOCK_MONOTONIC µs; UINT64_MAX: none
  if (sd_bus_get_timeout(bus_, &until) >= 0 && until != UINT64_MAX) {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    const std::uint64_t now_us =
        static_cast<std::uint64_t>(ts.tv_sec) * 1000000u + static_cast<std::uint64_t>(ts.tv_nsec) / 1000u;
    const std::uint64_t ms = until > now_us ? (until - now_us + 999) / 1000 : 0;
    if (ms < static_cast<std::uint64_t>(timeout_ms)) timeout_ms = static_cast<int>(ms);
  }
  // The link's own timers (scan polls, retries, deadlines): at most 50 ms late.
  if (!ended() && state_ != State::Streaming && timeout_ms > 50) timeout_ms = 50;
}

void BleLink::handle(const OnBytes& on_bytes) {
  if (bus_ == nullptr) return;
  on_bytes_ = &on_bytes;
  for (int i = 0; i < 4096; ++i) {  // bounded: one busy bus cannot starve the other inputs
    const int r = sd_bus_process(bus_, nullptr);
    if (r < 0) {
      fail(std::string("ble: the system bus connection failed: ") + std::strerror(-r));
      break;
    }
    if (r == 0) break;
  }
  on_bytes_ = nullptr;
  for (sd_bus_slot* s : finished_slots_) sd_bus_slot_unref(s);
  finished_slots_.clear();
  on_timers();
  pump_writes();
}

void BleLink::send(const std::vector<std::uint8_t>& bytes) {
  if (bytes.empty()) return;
  writes_.push_back(bytes);
  c_.write_queued += bytes.size();
}

// ---- State machine ----

void BleLink::begin_attempt() {
  ++gen_;
  state_ = State::Looking;
  refresh();
}

void BleLink::refresh() {
  if (refresh_pending_) return;
  refresh_pending_ = true;
  call("/", kObjMgr, "GetManagedObjects", nullptr, [this](sd_bus_message* reply, const std::string& err) {
    refresh_pending_ = false;
    if (reply == nullptr) {
      if (err.find("ServiceUnknown") != std::string::npos || err.find("NameHasNoOwner") != std::string::npos)
        attempt_failed("org.bluez is not on the system bus (is bluetoothd running?)");
      else
        attempt_failed("GetManagedObjects: " + err);
      return;
    }
    on_objects(reply);
  });
}

void BleLink::on_objects(sd_bus_message* reply) {
  Objects ob;
  const int r = read_objects(reply, ob);
  if (r < 0) {
    attempt_failed(std::string("GetManagedObjects: unreadable reply: ") + std::strerror(-r));
    return;
  }
  advance(ob);
}

void BleLink::advance(const Objects& ob) {
  if (adapter_path_.empty()) {
    for (const Objects::Adapter& a : ob.adapters) {
      const bool named = o_.adapter.empty() || a.path == o_.adapter || a.path == "/org/bluez/" + o_.adapter;
      if (named) {
        adapter_path_ = a.path;
        break;
      }
    }
    if (adapter_path_.empty()) {
      fail(o_.adapter.empty() ? "ble: no Bluetooth adapter (org.bluez.Adapter1) on the system bus"
                              : "ble: no adapter '" + o_.adapter + "'");
      return;
    }
    for (const Objects::Adapter& a : ob.adapters)
      if (a.path == adapter_path_ && !a.powered) {
        fail("ble: adapter " + adapter_path_ + " is powered off (bluetoothctl power on)");
        return;
      }
    log("ble: adapter " + adapter_path_);
  }
  const BleDevice* dev = nullptr;
  for (const BleDevice& d : ob.devices)
    if ((d.adapter.empty() || d.adapter == adapter_path_) && ble_device_matches(o_.target, d)) {
      dev = &d;
      break;
    }

  switch (state_) {
    case State::Looking:
    case State::Scanning:
      if (dev == nullptr) {
        if (state_ == State::Looking) {
          state_ = State::Scanning;
          log("ble: scanning for '" + o_.target + "'");
          // LE only; the filter is per client and ends with our discovery session.
          call(adapter_path_, kAdapter, "SetDiscoveryFilter",
               [](sd_bus_message* m) { return sd_bus_message_append(m, "a{sv}", 1, "Transport", "s", "le"); },
               [this](sd_bus_message*, const std::string& err) {
                 if (!err.empty()) log("ble: SetDiscoveryFilter: " + err + " (scanning without it)");
                 call(adapter_path_, kAdapter, "StartDiscovery", nullptr,
                      [this](sd_bus_message*, const std::string& e) {
                        if (!e.empty() && e.find("InProgress") == std::string::npos) {
                          attempt_failed("StartDiscovery: " + e);
                          return;
                        }
                        discovering_ = true;
                      });
               });
        }
        next_poll_ = Clock::now() + std::chrono::milliseconds(250);
        return;
      }
      device_path_ = dev->path;
      log("ble: found " + dev->address + (dev->name.empty() ? "" : " (" + dev->name + ")") + " at " + dev->path);
      if (discovering_) {
        discovering_ = false;
        call(adapter_path_, kAdapter, "StopDiscovery", nullptr, [](sd_bus_message*, const std::string&) {});
      }
      if (dev->connected && dev->services_resolved) {
        state_ = State::Resolving;
        advance(ob);  // already connected (another client, or a previous run): go on
        return;
      }
      connect_device();
      return;
    case State::Resolving: {
      if (dev == nullptr || !dev->services_resolved) {
        next_poll_ = Clock::now() + std::chrono::milliseconds(200);
        return;
      }
      std::string why;
      if (!pick_gatt(device_path_, ob.services, ob.chars, pick_, why)) {
        attempt_failed(why);
        return;
      }
      log("ble: " + pick_.profile + " service " + pick_.service + ": notify " + pick_.notify_char +
          (pick_.write_char.empty() ? ", not writable"
                                    : ", write " + pick_.write_char +
                                          (pick_.write_with_response ? " (with response)" : "")));
      subscribe();
      return;
    }
    default:
      return;
  }
}

void BleLink::connect_device() {
  state_ = State::Connecting;
  log("ble: connecting to " + device_path_);
  call(device_path_, kDevice, "Connect", nullptr, [this](sd_bus_message*, const std::string& err) {
    if (!err.empty() && err.find("AlreadyConnected") == std::string::npos) {
      attempt_failed("Connect: " + err);
      return;
    }
    state_ = State::Resolving;
    refresh();
  });
}

void BleLink::subscribe() {
  state_ = State::Subscribing;
  call(pick_.notify_char, kChar, "StartNotify", nullptr, [this](sd_bus_message*, const std::string& err) {
    if (!err.empty() && err.find("InProgress") == std::string::npos) {
      attempt_failed("StartNotify: " + err);
      return;
    }
    state_ = State::Streaming;
    ++c_.connects;
    if (ever_streamed_) ++c_.reconnects;
    ever_streamed_ = true;
    log("ble: streaming from " + device_path_ + (c_.connects > 1 ? " (reconnect " + std::to_string(c_.reconnects) + ")" : ""));
  });
}

int BleLink::on_signal(sd_bus_message* m) {
  const char* path_c = sd_bus_message_get_path(m);
  if (path_c == nullptr || device_path_.empty()) return 0;
  const std::string path = path_c;
  if (sd_bus_message_is_signal(m, kObjMgr, "InterfacesRemoved")) {
    const char* obj = nullptr;
    if (sd_bus_message_read_basic(m, 'o', &obj) >= 0 && obj != nullptr && device_path_ == obj &&
        state_ != State::Waiting && !ended())
      lost("the device object was removed");
    return 0;
  }
  if (path != device_path_ && !starts_with(path, device_path_ + "/")) return 0;
  const char* iface = nullptr;
  if (sd_bus_message_read_basic(m, 's', &iface) < 0 || iface == nullptr) return 0;
  PropMap changed;
  if (read_props(m, changed) < 0) return 0;
  const std::string i = iface;
  if (i == kChar && path == pick_.notify_char && (state_ == State::Streaming || state_ == State::Subscribing)) {
    auto it = changed.find("Value");
    if (it == changed.end()) return 0;
    ++c_.notifications;
    c_.bytes += it->second.bytes.size();
    if (on_bytes_ != nullptr && *on_bytes_ && !it->second.bytes.empty())
      (*on_bytes_)(hal::ConstBytes(it->second.bytes.data(), it->second.bytes.size()));
    return 0;
  }
  if (i == kDevice && path == device_path_) {
    const auto conn = changed.find("Connected");
    const auto res = changed.find("ServicesResolved");
    const bool down = (conn != changed.end() && !conn->second.b) || (res != changed.end() && !res->second.b);
    if (down && (state_ == State::Streaming || state_ == State::Subscribing || state_ == State::Resolving))
      lost(conn != changed.end() && !conn->second.b ? "disconnected" : "services no longer resolved");
    else if (res != changed.end() && res->second.b && state_ == State::Resolving)
      refresh();
  }
  return 0;
}

void BleLink::lost(const std::string& why) {
  const Clock::time_point now = Clock::now();
  const auto round = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o_.retry_s + o_.timeout_s));
  if (state_ == State::Streaming) {
    ++c_.disconnects;
    log("ble: link lost: " + why);
    deadline_ = now + round;  // one round to come back (every round with --keep-open)
  } else {
    if (ever_streamed_ && o_.keep_trying && now >= deadline_) deadline_ = now + round;
    ++c_.attempts_failed;
    log("ble: attempt failed: " + why);
  }
  write_in_flight_ = false;  // its reply belongs to the old attempt
  ++gen_;
  state_ = State::Waiting;
  retry_at_ = now + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o_.retry_s));
}

void BleLink::attempt_failed(const std::string& why) {
  if (ended()) return;
  if (Clock::now() >= deadline_ && !(ever_streamed_ && o_.keep_trying)) {
    fail("ble: '" + o_.target + "': " + why);
    return;
  }
  lost(why);
}

void BleLink::fail(const std::string& why) {
  if (ended()) return;
  error_ = why;
  ++gen_;
  state_ = ever_streamed_ ? State::Ended : State::Failed;  // marg-recv prints error() at the end
}

void BleLink::on_timers() {
  if (ended()) return;
  const Clock::time_point now = Clock::now();
  const bool connecting = state_ == State::Looking || state_ == State::Scanning ||
                          state_ == State::Connecting || state_ == State::Resolving ||
                          state_ == State::Subscribing;
  if (connecting && now >= deadline_) {
    std::string what;
    switch (state_) {
      case State::Looking:
      case State::Scanning: what = "device '" + o_.target + "' not found within " + seconds(o_.timeout_s); break;
      case State::Connecting: what = "no connection within " + seconds(o_.timeout_s); break;
      case State::Resolving: what = "services not resolved within " + seconds(o_.timeout_s); break;
      default: what = "no subscription within " + seconds(o_.timeout_s); break;
    }
    if (discovering_) {
      discovering_ = false;
      call(adapter_path_, kAdapter, "StopDiscovery", nullptr, [](sd_bus_message*, const std::string&) {});
    }
    if (ever_streamed_ && o_.keep_trying) {
      lost(what);
    } else {
      fail(ever_streamed_ ? "ble: link lost and not back: " + what : "ble: " + what);
    }
    return;
  }
  if ((state_ == State::Scanning || state_ == State::Resolving) && now >= next_poll_) {
    next_poll_ = now + std::chrono::milliseconds(250);
    refresh();
  }
  if (state_ == State::Waiting && now >= retry_at_) begin_attempt();
}

void BleLink::pump_writes() {
  if (state_ != State::Streaming || write_in_flight_ || writes_.empty()) return;
  if (pick_.write_char.empty()) {
    // Nothing to write to: every queued byte is counted as failed, not kept forever.
    for (const auto& w : writes_) {
      c_.write_errors += 1;
      c_.write_queued -= w.size();
    }
    writes_.clear();
    log("ble: the bridge has no writable characteristic: downlink bytes dropped (counted)");
    return;
  }
  std::vector<std::uint8_t>& head = writes_.front();
  const std::size_t n = std::min(head.size(), pick_.write_chunk);
  std::vector<std::uint8_t> chunk(head.begin(), head.begin() + static_cast<std::ptrdiff_t>(n));
  const char* type = pick_.write_with_response ? "request" : "command";
  write_in_flight_ = true;
  call(
      pick_.write_char, kChar, "WriteValue",
      [&chunk, type](sd_bus_message* m) {
        int r = sd_bus_message_append_array(m, 'y', chunk.data(), chunk.size());
        if (r >= 0) r = sd_bus_message_append(m, "a{sv}", 1, "type", "s", type);
        return r;
      },
      [this, n](sd_bus_message*, const std::string& err) {
        write_in_flight_ = false;
        if (writes_.empty()) return;
        std::vector<std::uint8_t>& h = writes_.front();
        const std::size_t k = std::min(n, h.size());
        h.erase(h.begin(), h.begin() + static_cast<std::ptrdiff_t>(k));
        if (h.empty()) writes_.pop_front();
        c_.write_queued -= k;
        if (err.empty()) {
          ++c_.writes;
          c_.write_bytes += k;
        } else {
          ++c_.write_errors;
          log("ble: WriteValue: " + err + " (" + std::to_string(k) + " bytes dropped)");
        }
      });
}

}  // namespace marg_recv
