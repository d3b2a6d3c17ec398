// marg-recv: receives the node's stream (binary frames, docs/protocol.md, or text lines) from
// serial devices (also /dev/rfcomm*, ptys, files, stdin), TCP (listening or connecting) and
// Bluetooth LE (a GATT central through BlueZ's D-Bus API),
// counts what the link did to it, records CSV for marg-eval, and serves the live view.
// One thread, one poll loop; see usage() and tools/recv/README.md.
#include <poll.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "marg_recv/ble.hpp"
#include "marg_recv/body_out.hpp"
#include "marg_recv/calview.hpp"
#include "marg_recv/http.hpp"
#include "marg_recv/io.hpp"
#include "marg_recv/receiver.hpp"
#include "marg_recv/stream.hpp"
#include "proto/command.hpp"

#ifndef MARG_RECV_WEB_DIR
#define MARG_RECV_WEB_DIR "tools/recv/web"
#endif

namespace {

using marg_recv::Clock;

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

int usage() {
  std::fprintf(stderr,
      "usage: marg-recv [--serial PATH [--baud N]]... [--connect HOST:PORT]... [--listen [HOST:]PORT]\n"
      "                 [--ble NAME_OR_ADDRESS]... [--ble-adapter hciN] [--ble-timeout S] [--send-hex HEX]...\n"
      "                 [--send-cmd TEXT]...\n"
      "                 [--format binary|text] [--out FILE.csv] [--node N] [--out-all FILE.csv]\n"
      "                 [--aligned DIR] [--max-gap S] [--clock-window S] [--body CONFIG --body-out FILE]\n"
      "                 [--http [HOST:]PORT] [--web-dir DIR] [--three-dir DIR] [--view-hz HZ]\n"
      "                 [--duration S] [--frames N] [--idle-timeout S] [--keep-open] [--once] [--quiet]\n"
      "inputs (any number, at least one):\n"
      "  --serial PATH      tty, /dev/rfcomm*, pty, file or - (stdin); raw 8N1 at --baud (default 115200)\n"
      "  --connect H:P      TCP client, e.g. to a serial-to-TCP bridge (node-sim --tcp pairs with --listen)\n"
      "  --listen [H:]P     TCP server, one stream per accepted connection (host default 127.0.0.1,\n"
      "                     port 0 = any free port, printed on stderr)\n"
      "  --ble NAME|ADDR    Bluetooth LE central through BlueZ (system bus): a Nordic UART Service or\n"
      "                     HM-10 bridge by name or address; reconnects after a loss\n"
      "  --ble-adapter A    adapter (hci0, or its object path; default the first one)\n"
      "  --ble-timeout S    to find, connect and subscribe, and to come back after a loss (default 10)\n"
      "  --send-hex HEX     downlink bytes written to the BLE bridge (write without response) once\n"
      "                     subscribed, in order; e.g. --send-hex '01 02 0a'\n"
      "  --send-cmd TEXT    a command (docs/protocol.md section 11) as a command frame, request ids\n"
      "                     1, 2, ... in order, with --send-hex in the order given; replies print\n"
      "  --format F         binary (default) or text (node lines seq,t_us,qw,qx,qy,qz,0xFLAGS; node id 0)\n"
      "outputs:\n"
      "  --out FILE         t,qw,qx,qy,qz (t in s, initialised samples only: marg-eval --estimate)\n"
      "                     for --node N (default: the first node seen); {id} in FILE: one file per node\n"
      "  --out-all FILE     every good frame of every node, all fields\n"
      "  --aligned DIR      per node: nodeID.aligned.csv (every frame with its time on the receiver's\n"
      "                     clock and gaps marked), nodeID.sync.csv (raw stamp, arrival: marg-body's\n"
      "                     clock pairs), nodeID.csv (raw-block frames in the recording format)\n"
      "  --max-gap S        a longer step of node time, or lost frames, marks a gap (default 0.1)\n"
      "  --clock-window S   node time the live clock map looks back over (default 60, at least 4)\n"
      "  --body CONFIG      joint angles live (docs/body.md) from frames with the raw block, written\n"
      "  --body-out FILE    to FILE as they are due (marg-body's joints.csv columns; exit status 3\n"
      "                     when no pose calibration was accepted; the live page's \"calibrate\n"
      "                     now\" starts another pose window)\n"
      "  --http [H:]P       live view at http://H:P/ (host default 127.0.0.1)\n"
      "stopping (else: SIGINT/SIGTERM, or the end of every input stream):\n"
      "  --duration S, --frames N (good frames, all nodes), --idle-timeout S (no frame for S s)\n"
      "  --keep-open        do not stop when the inputs end: reopen serial/--connect inputs every second\n"
      "  --once             with --listen: stop when the connections accepted so far have all closed\n"
      "  --quiet            no live stats line (once a second on stderr); the summary still prints\n");
  return 2;
}

bool parse_double(const char* s, double& v) {
  char* end = nullptr;
  v = std::strtod(s, &end);
  return end != s && *end == '\0' && v >= 0;
}

bool parse_ul(const char* s, unsigned long long max, unsigned long long& v) {
  char* end = nullptr;
  v = std::strtoull(s, &end, 10);
  return end != s && *end == '\0' && v <= max;
}

struct BleInput {
  std::string name;
  std::unique_ptr<marg_recv::BleLink> link;
  std::unique_ptr<marg_recv::StreamDecoder> dec;
};

struct Input {
  enum class Kind { Serial, Connect, Accepted } kind = Kind::Serial;
  std::string spec;  ///< path or host:port
  std::string name;
  unsigned baud = 115200;
  int fd = -1;
  bool ended = false;
  Clock::time_point retry_at{};
  std::unique_ptr<marg_recv::StreamDecoder> dec;
};

bool is_char_device(const std::string& path) {
  struct stat st{};
  return path != "-" && ::stat(path.c_str(), &st) == 0 && S_ISCHR(st.st_mode);
}

// Downlink bytes (a command frame) to a descriptor marg-recv reads the stream from: only a
// tty or a socket (never a file or a pipe being replayed); false when it cannot take them now.
bool write_downlink(int fd, const std::vector<std::uint8_t>& bytes, std::string& why) {
  struct stat st{};
  if (fd < 0 || ::fstat(fd, &st) != 0 || !(S_ISCHR(st.st_mode) || S_ISSOCK(st.st_mode))) {
    why = "the link cannot carry commands (not a tty or a socket)";
    return false;
  }
  std::size_t off = 0;
  for (int tries = 0; off < bytes.size() && tries < 100; ++tries) {
    const ssize_t n = ::write(fd, bytes.data() + off, bytes.size() - off);
    if (n > 0) {
      off += static_cast<std::size_t>(n);
    } else if (n < 0 && errno != EINTR && errno != EAGAIN && errno != EWOULDBLOCK) {
      why = std::string("write: ") + std::strerror(errno);
      return false;
    } else if (n < 0 && errno != EINTR) {
      ::usleep(1000);  // a full buffer: at most 100 ms for one command frame (≤ 171 bytes)
    }
  }
  if (off < bytes.size()) why = "write: the link took no bytes for 100 ms";
  return off == bytes.size();
}

bool open_input(Input& in, std::string& err) {
  if (in.kind == Input::Kind::Serial) {
    in.fd = marg_recv::open_serial(in.spec, in.baud, err, is_char_device(in.spec));
  } else {
    std::string host, port;
    if (!marg_recv::split_host_port(in.spec, "127.0.0.1", host, port)) {
      err = "bad HOST:PORT '" + in.spec + "'";
      return false;
    }
    in.fd = marg_recv::tcp_connect(host, port, err);
  }
  return in.fd >= 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<Input> inputs;
  std::vector<std::string> listen_specs;
  std::vector<BleInput> bles;
  marg_recv::BleOptions ble_opt;
  std::vector<std::vector<std::uint8_t>> downlink;
  unsigned commands = 0;
  marg_recv::ReceiverOptions ro;
  marg_recv::Format format = marg_recv::Format::Binary;
  std::string http_spec, web_dir = MARG_RECV_WEB_DIR, three_dir;
  double duration = 0, idle_timeout = 0;
  unsigned long long max_frames = 0;
  bool keep_open = false, once = false, quiet = false;
  std::string body_config, body_out;
  unsigned baud = 115200;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has = i + 1 < argc;
    unsigned long long u = 0;
    if (a == "--serial" && has) {
      Input in;
      in.kind = Input::Kind::Serial;
      in.spec = argv[++i];
      in.name = in.spec == "-" ? "stdin" : in.spec;
      inputs.push_back(std::move(in));
    } else if (a == "--baud" && has) {
      if (!parse_ul(argv[++i], 4000000, u)) return usage();
      baud = static_cast<unsigned>(u);
      if (!inputs.empty() && inputs.back().kind == Input::Kind::Serial) inputs.back().baud = baud;
    } else if (a == "--connect" && has) {
      Input in;
      in.kind = Input::Kind::Connect;
      in.spec = argv[++i];
      in.name = "tcp " + in.spec;
      inputs.push_back(std::move(in));
    } else if (a == "--ble" && has) {
      BleInput b;
      b.name = std::string("ble ") + argv[++i];
      bles.push_back(std::move(b));  // the link is made after the loop, with all --ble-* options
    } else if (a == "--ble-adapter" && has) {
      ble_opt.adapter = argv[++i];
    } else if (a == "--ble-timeout" && has) {
      if (!parse_double(argv[++i], ble_opt.timeout_s) || ble_opt.timeout_s <= 0) return usage();
    } else if (a == "--send-hex" && has) {
      std::vector<std::uint8_t> bytes;
      if (!marg_recv::parse_hex(argv[i + 1], bytes) || bytes.empty()) {
        std::fprintf(stderr, "marg-recv: --send-hex '%s': not hex bytes\n", argv[i + 1]);
        return usage();
      }
      ++i;
      downlink.push_back(std::move(bytes));
    } else if (a == "--send-cmd" && has) {
      const std::string text = argv[++i];
      std::vector<std::uint8_t> bytes(proto::kMaxCommandWire);
      const auto req = static_cast<std::uint16_t>(++commands);
      proto::Command cmd;
      const proto::Reason why = proto::parse_command(text.data(), text.size(), cmd);
      const std::size_t n = proto::encode_command(req, text.data(), text.size(), hal::Bytes(bytes.data(), bytes.size()));
      if (why != proto::Reason::Ok || n == 0) {
        std::fprintf(stderr, "marg-recv: --send-cmd '%s': %s\n", text.c_str(),
                     n == 0 ? "too long" : proto::reason_name(why));
        return usage();
      }
      bytes.resize(n);
      downlink.push_back(std::move(bytes));
    } else if (a == "--listen" && has) {
      listen_specs.push_back(argv[++i]);
    } else if (a == "--format" && has) {
      const std::string f = argv[++i];
      if (f == "binary") format = marg_recv::Format::Binary;
      else if (f == "text") format = marg_recv::Format::Text;
      else return usage();
    } else if (a == "--out" && has) {
      ro.out_path = argv[++i];
    } else if (a == "--node" && has) {
      if (!parse_ul(argv[++i], 255, u)) return usage();
      ro.out_node = static_cast<int>(u);
    } else if (a == "--out-all" && has) {
      ro.out_all_path = argv[++i];
    } else if (a == "--body" && has) {
      body_config = argv[++i];
    } else if (a == "--body-out" && has) {
      body_out = argv[++i];
    } else if (a == "--aligned" && has) {
      ro.aligned_dir = argv[++i];
    } else if (a == "--max-gap" && has) {
      if (!parse_double(argv[++i], ro.max_gap_s) || !(ro.max_gap_s > 0)) {
        std::fprintf(stderr, "marg-recv: --max-gap '%s': seconds > 0\n", argv[i]);
        return usage();
      }
    } else if (a == "--clock-window" && has) {
      if (!parse_double(argv[++i], ro.clock.window_s) || !(ro.clock.window_s >= 2 * ro.clock.min_span_s)) {
        std::fprintf(stderr, "marg-recv: --clock-window '%s': seconds >= %g (twice the span before a rate)\n",
                     argv[i], 2 * ro.clock.min_span_s);
        return usage();
      }
    } else if (a == "--http" && has) {
      http_spec = argv[++i];
    } else if (a == "--web-dir" && has) {
      web_dir = argv[++i];
    } else if (a == "--three-dir" && has) {
      three_dir = argv[++i];
    } else if (a == "--view-hz" && has) {
      if (!parse_double(argv[++i], ro.view_hz)) return usage();
    } else if (a == "--duration" && has) {
      if (!parse_double(argv[++i], duration)) return usage();
    } else if (a == "--idle-timeout" && has) {
      if (!parse_double(argv[++i], idle_timeout)) return usage();
    } else if (a == "--frames" && has) {
      if (!parse_ul(argv[++i], ~0ull, max_frames)) return usage();
    } else if (a == "--keep-open") {
      keep_open = true;
    } else if (a == "--once") {
      once = true;
    } else if (a == "--quiet") {
      quiet = true;
    } else if (a == "-h" || a == "--help") {
      usage();
      return 0;
    } else {
      std::fprintf(stderr, "marg-recv: unknown or incomplete argument '%s'\n", a.c_str());
      return usage();
    }
  }
  if (inputs.empty() && listen_specs.empty() && bles.empty()) return usage();
  if (body_config.empty() != body_out.empty()) {
    std::fprintf(stderr, "marg-recv: --body and --body-out go together\n");
    return usage();
  }
  if (!downlink.empty() && bles.empty()) {
    std::fprintf(stderr, "marg-recv: --send-hex / --send-cmd need a --ble link\n");
    return usage();
  }
  // Reply frames (docs/protocol.md section 11), from any link: printed, and handed to the
  // calibration panel's session of that node when it asked.
  std::map<int, marg_recv::MagCalView> calviews;
  const auto attach_replies = [&calviews](marg_recv::StreamDecoder& dec, const std::string& name) {
    dec.on_reply = [&calviews, name](const proto::Reply& r) {
      char line[proto::kMaxReplyText + 64];
      (void)proto::format_reply_line(r, line, sizeof line);
      std::fprintf(stderr, "marg-recv: %s: node %u reply: %s", name.c_str(), static_cast<unsigned>(r.node_id), line);
      const auto it = calviews.find(r.node_id);
      if (it != calviews.end()) (void)it->second.on_reply(r);
    };
  };
  for (Input& in : inputs) {
    in.dec = std::make_unique<marg_recv::StreamDecoder>(format);
    attach_replies(*in.dec, in.name);
  }
  ble_opt.keep_trying = keep_open;
  for (BleInput& b : bles) {
    marg_recv::BleOptions o = ble_opt;
    o.target = b.name.substr(4);
    b.link = std::make_unique<marg_recv::BleLink>(o);
    b.dec = std::make_unique<marg_recv::StreamDecoder>(format);
    attach_replies(*b.dec, b.name);
    for (const auto& d : downlink) b.link->send(d);
  }

  struct sigaction sa{};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);  // no SA_RESTART: poll returns at once
  sigaction(SIGTERM, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);

  if (!ro.aligned_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(ro.aligned_dir, ec);
    if (ec) {
      std::fprintf(stderr, "marg-recv: --aligned %s: %s\n", ro.aligned_dir.c_str(), ec.message().c_str());
      return 1;
    }
  }
  marg_recv::Receiver rx(ro);
  std::string err;
  if (!rx.open(err)) {
    std::fprintf(stderr, "marg-recv: %s\n", err.c_str());
    return 1;
  }
  std::unique_ptr<marg_recv::BodyOutput> live_body;
  if (!body_config.empty()) {
    live_body = std::make_unique<marg_recv::BodyOutput>();
    if (!live_body->open(body_config, body_out, ro.max_gap_s, err)) {
      std::fprintf(stderr, "marg-recv: --body %s\n", err.c_str());
      return 1;
    }
    rx.set_frame_hook([&live_body](const marg_recv::Sample& s, double t_host) { live_body->on_sample(s, t_host); });
  }
  for (Input& in : inputs) {
    if (!open_input(in, err)) {
      std::fprintf(stderr, "marg-recv: %s\n", err.c_str());
      return 1;
    }
    std::fprintf(stderr, "marg-recv: reading %s\n", in.name.c_str());
  }
  for (BleInput& b : bles) {
    if (!b.link->open(err)) {
      std::fprintf(stderr, "marg-recv: %s\n", err.c_str());
      return 1;
    }
    std::fprintf(stderr, "marg-recv: reading %s\n", b.name.c_str());
  }
  std::vector<int> listeners;
  for (const std::string& spec : listen_specs) {
    std::string host, port;
    if (!marg_recv::split_host_port(spec, "127.0.0.1", host, port)) return usage();
    const int fd = marg_recv::tcp_listen(host, port, err);
    if (fd < 0) {
      std::fprintf(stderr, "marg-recv: --listen %s\n", err.c_str());
      return 1;
    }
    listeners.push_back(fd);
    std::fprintf(stderr, "marg-recv: listening on %s\n", marg_recv::bound(fd).c_str());
  }
  std::unique_ptr<marg_recv::HttpServer> http;
  if (!http_spec.empty()) {
    if (three_dir.empty()) three_dir = marg_recv::find_three_dir(web_dir);
    if (three_dir.empty())
      std::fprintf(stderr, "marg-recv: three.js not found (apt-get install libjs-three, or npm ci in %s)\n",
                   web_dir.c_str());
    http = std::make_unique<marg_recv::HttpServer>(web_dir, three_dir);
    std::string host, port;
    if (!marg_recv::split_host_port(http_spec, "127.0.0.1", host, port)) return usage();
    if (!http->listen(host, port, err)) {
      std::fprintf(stderr, "marg-recv: --http %s\n", err.c_str());
      return 1;
    }
    std::fprintf(stderr, "marg-recv: live view on http://%s/\n", http->address().c_str());
  }

  const auto links = [&]() {
    std::vector<marg_recv::LinkInfo> l;
    for (const Input& in : inputs) l.push_back({in.name, in.fd >= 0, in.dec->counters()});
    for (const BleInput& b : bles) l.push_back({b.name, b.link->streaming(), b.dec->counters()});
    return l;
  };
  const auto on_sample = [&](const marg_recv::Sample& s, const std::string& link, Clock::time_point t) {
    rx.on_sample(s, link, t);
    const auto it = calviews.find(s.node);
    if (it != calviews.end()) it->second.on_sample(s);
  };
  // The calibration panel's commands go out on the link the node's frames come from.
  std::uint16_t next_req = 0x8000;  // --send-cmd numbers from 1
  const auto send_commands = [&](int node, const std::vector<marg_recv::CalCommand>& cmds) {
    const auto nv = rx.nodes().find(node);
    for (const marg_recv::CalCommand& c : cmds) {
      const std::vector<std::uint8_t> frame = marg_recv::command_frame(c);
      std::string why = "no link for node " + std::to_string(node);
      bool sent = false;
      // A text-format stream is checked first: its link must not carry a frame at all.
      if (format != marg_recv::Format::Binary) {
        why = "commands need the binary format";
      } else if (nv != rx.nodes().end()) {
        why = "the link " + nv->second.link + " is closed";
        for (Input& in : inputs)
          if (in.name == nv->second.link && in.fd >= 0) sent = write_downlink(in.fd, frame, why);
        for (BleInput& b : bles)
          if (b.name == nv->second.link) {
            b.link->send(frame);  // queued; written without response once subscribed (counted)
            sent = true;
          }
      }
      std::fprintf(stderr, "marg-recv: node %d: command %u '%s'%s%s\n", node, static_cast<unsigned>(c.req),
                   c.text.c_str(), sent ? " sent" : ": not sent: ", sent ? "" : why.c_str());
      if (!sent) {
        calviews[node].send_failed("'" + c.text + "' not sent: " + why);
        return false;
      }
    }
    return true;
  };
  if (http) {
    http->state = [&]() {
      const Clock::time_point t = Clock::now();
      std::string j = rx.stats_json(links(), t);
      if (live_body) j = "{\"body\":" + live_body->json(marg_recv::receiver_seconds(t)) + "," + j.substr(1);
      return "{\"event_clients\":" + std::to_string(http->event_clients()) + "," + j.substr(1);
    };
    http->hello = [&]() {
      // The body state first: a page that closes its stream after the first stats (?stats=1) has it.
      std::string e;
      // The plots' history before the body event, which adds its row after it.
      if (live_body)
        e += "event: bodyhistory\ndata: " + live_body->history_json() + "\n\nevent: body\ndata: " +
             live_body->json(marg_recv::receiver_seconds(Clock::now())) + "\n\n";
      e += "event: stats\ndata: " + rx.stats_json(links(), Clock::now()) + "\n\n";
      for (const std::string& h : rx.history_json()) e += "event: history\ndata: " + h + "\n\n";
      e += "event: calbins\ndata: " + marg_recv::bin_centres_json() + "\n\n";
      for (const auto& [id, v] : calviews) e += "event: cal\ndata: " + v.json(id) + "\n\n";
      return e;
    };
    // POST /api/cal/mag/start?node=N, /api/cal/mag/stop?node=N: the calibration panel;
    // POST /api/body/calibrate?in=S: the skeleton view's "calibrate now" (a pose window S s on).
    http->post = [&](const std::string& path, const std::string& query, std::string& body) {
      if (path == "/api/body/calibrate") {
        if (!live_body) {
          body = "{\"error\":\"marg-recv runs without --body\"}";
          return 409;
        }
        const auto at = query.find("in=");
        const std::string val = at == std::string::npos ? "3" : query.substr(at + 3, query.find('&', at) - at - 3);
        double in_s = 0.0;
        std::string why;
        const double now = marg_recv::receiver_seconds(Clock::now());
        bool ok = parse_double(val.c_str(), in_s);
        if (!ok) why = "in=" + val + ": not a number of seconds";
        else ok = live_body->calibrate_now(now, in_s, why);
        if (!ok) {
          body = "{\"error\":" + marg_recv::json_string(why) + "}";
          return 409;
        }
        body = live_body->json(now);
        http->broadcast("body", body);
        return 200;
      }
      const bool start = path == "/api/cal/mag/start";
      if (!start && path != "/api/cal/mag/stop") {
        body = "{\"error\":\"no such action\"}";
        return 404;
      }
      unsigned long long id = 0;
      const auto at = query.find("node=");
      const std::string val = at == std::string::npos ? "" : query.substr(at + 5, query.find('&', at) - at - 5);
      if (!parse_ul(val.c_str(), 255, id) || rx.nodes().count(static_cast<int>(id)) == 0) {
        body = "{\"error\":\"no such node\"}";
        return 400;
      }
      const int node = static_cast<int>(id);
      marg_recv::MagCalView& v = calviews[node];
      const auto cmds = start ? v.start(rx.nodes().at(node).last.has_raw, next_req, Clock::now()) : v.stop(next_req);
      if (cmds.empty()) {
        body = "{\"error\":\"no calibration session runs\"}";
        return 409;
      }
      const bool ok = send_commands(node, cmds);
      body = v.json(node);
      http->broadcast("cal", body);
      (void)v.take_changed();
      return ok ? 200 : 409;
    };
  }

  const Clock::time_point start = Clock::now();
  Clock::time_point next_stats = start + std::chrono::seconds(1);
  Clock::time_point next_cal_push = start;
  Clock::time_point next_body_push = start;
  std::map<int, marg_recv::MagCalView::State> cal_pushed_state;
  std::string reason = "signal";
  bool input_failed = false;
  bool accepted_any = false;
  std::vector<pollfd> fds;
  std::vector<std::uint8_t> buf(65536);
  for (;;) {
    if (g_stop) break;
    Clock::time_point now = Clock::now();
    if (live_body) live_body->poll(marg_recv::receiver_seconds(now));
    if (duration > 0 && now - start >= std::chrono::duration<double>(duration)) {
      reason = "duration";
      break;
    }
    if (max_frames > 0 && rx.frames() >= max_frames) {
      reason = "frames";
      break;
    }
    if (idle_timeout > 0 && rx.frames() > 0 &&
        now - rx.last_frame_time() >= std::chrono::duration<double>(idle_timeout)) {
      reason = "idle";
      break;
    }
    bool any_open = false;
    for (const Input& in : inputs) any_open = any_open || !in.ended;
    for (const BleInput& b : bles) any_open = any_open || !b.link->ended();
    if (!keep_open && !any_open && (listeners.empty() || (once && accepted_any))) {
      reason = "end of stream";
      break;
    }
    // Re-open ended serial / --connect inputs (--keep-open), quietly, once a second.
    for (Input& in : inputs) {
      if (!in.ended || in.kind == Input::Kind::Accepted || !keep_open || now < in.retry_at) continue;
      std::string e;
      in.retry_at = now + std::chrono::seconds(1);
      if (open_input(in, e)) {
        in.ended = false;
        std::fprintf(stderr, "marg-recv: reopened %s\n", in.name.c_str());
      }
    }

    fds.clear();
    for (const Input& in : inputs) fds.push_back({in.ended ? -1 : in.fd, POLLIN, 0});
    const std::size_t n_inputs = fds.size();
    for (int l : listeners) fds.push_back({l, POLLIN, 0});
    int timeout_ms = http && http->event_clients() > 0 ? 10 : 100;
    const std::size_t ble_at = fds.size();
    for (const BleInput& b : bles) b.link->fill(fds, timeout_ms);
    const std::size_t http_at = fds.size();
    if (http) http->fill(fds);
    const int r = ::poll(fds.data(), fds.size(), timeout_ms);
    if (r < 0 && errno != EINTR) {
      std::fprintf(stderr, "marg-recv: poll: %s\n", std::strerror(errno));
      reason = "error";
      break;
    }
    now = Clock::now();
    for (std::size_t i = 0; r > 0 && i < n_inputs; ++i) {
      Input& in = inputs[i];
      const short re = fds[i].revents;
      if (re == 0) continue;
      bool end = false;
      if ((re & POLLIN) != 0) {
        // Read what is there now (bounded, so one busy link cannot starve the rest).
        for (int k = 0; k < 16; ++k) {
          const ssize_t n = ::read(in.fd, buf.data(), buf.size());
          if (n > 0) {
            // The arrival time of these bytes: after the read returned (never before they came;
            // the poll's time would be early for bytes that came while earlier ones were decoded).
            const Clock::time_point arrived = Clock::now();
            in.dec->feed(hal::ConstBytes(buf.data(), static_cast<std::size_t>(n)),
                         [&](const marg_recv::Sample& s) { on_sample(s, in.name, arrived); });
            if (max_frames > 0 && rx.frames() >= max_frames) break;
            continue;
          }
          if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
          if (n < 0 && errno == EINTR) continue;
          end = true;  // 0: EOF; EIO: the pty/rfcomm hung up; others: the link failed
          break;
        }
      } else if ((re & (POLLHUP | POLLERR | POLLNVAL)) != 0) {
        end = true;
      }
      if (end) {
        ::close(in.fd);
        in.fd = -1;
        in.ended = true;
        in.retry_at = now + std::chrono::seconds(1);
        std::fprintf(stderr, "marg-recv: %s: end of stream\n", in.name.c_str());
      }
    }
    for (std::size_t j = 0; r > 0 && j < listeners.size(); ++j) {
      if ((fds[n_inputs + j].revents & POLLIN) == 0) continue;
      for (;;) {
        std::string peer;
        const int fd = marg_recv::tcp_accept(listeners[j], peer);
        if (fd < 0) break;
        Input in;
        in.kind = Input::Kind::Accepted;
        in.fd = fd;
        in.spec = peer;
        in.name = "tcp " + peer;
        in.dec = std::make_unique<marg_recv::StreamDecoder>(format);
        attach_replies(*in.dec, in.name);
        std::fprintf(stderr, "marg-recv: connection from %s\n", peer.c_str());
        inputs.push_back(std::move(in));
        accepted_any = true;
      }
    }
    (void)ble_at;  // the BLE links are processed every turn, whatever poll said of their bus
    for (BleInput& b : bles) {
      const bool was_ended = b.link->ended();
      b.link->handle([&](hal::ConstBytes data) {
        const Clock::time_point arrived = Clock::now();
        b.dec->feed(data, [&](const marg_recv::Sample& s) { on_sample(s, b.name, arrived); });
      });
      for (const std::string& l : b.link->take_log()) std::fprintf(stderr, "marg-recv: %s: %s\n", b.name.c_str(), l.c_str());
      if (!was_ended && b.link->failed()) input_failed = true;
      else if (!was_ended && b.link->ended()) std::fprintf(stderr, "marg-recv: %s: end of stream\n", b.name.c_str());
    }
    if (input_failed) {
      reason = "error";
      break;
    }
    if (http) {
      http->handle(fds.data() + http_at, fds.size() - http_at);
      for (const std::string& s : rx.due_samples(now)) http->broadcast("sample", s);
      // The calibration panel: the node's status once a second, the page's view at ≤ 5 Hz.
      for (auto& [id, v] : calviews) {
        const auto cmds = v.poll(now, next_req);
        if (!cmds.empty()) (void)send_commands(id, cmds);
      }
      // The skeleton view (--body): its state and last row at 10 Hz.
      if (live_body && now >= next_body_push) {
        next_body_push = now + std::chrono::milliseconds(100);
        http->broadcast("body", live_body->json(marg_recv::receiver_seconds(now)));
      }
      // A new state (a reply arrived) goes out at once, other changes at most every 200 ms.
      const bool due = now >= next_cal_push;
      if (due) next_cal_push = now + std::chrono::milliseconds(200);
      for (auto& [id, v] : calviews) {
        auto& last = cal_pushed_state[id];
        if ((due || v.state() != last) && v.take_changed()) {
          last = v.state();
          http->broadcast("cal", v.json(id));
        }
      }
    }
    if (now >= next_stats) {
      next_stats += std::chrono::seconds(1);
      if (next_stats < now) next_stats = now + std::chrono::seconds(1);
      if (http) http->broadcast("stats", rx.stats_json(links(), now));
      rx.flush();
      if (live_body) live_body->flush();
      if (!quiet) {
        std::string line = "marg-recv: " + std::to_string(static_cast<int>(
                                               std::chrono::duration<double>(now - start).count())) + " s";
        for (const auto& [id, v] : rx.nodes()) {
          const proto::SeqStats& st = v.seq.stats();
          char b[240];
          std::snprintf(b, sizeof b, " | node %d: %u frames, %.1f Hz, gaps %u (lost %u)", id, st.frames,
                        now - v.last_arrival > std::chrono::milliseconds(1500) ? 0.0 : v.rate_hz, st.gaps,
                        st.lost);
          line += b;
          if (v.clock.fitted())
            std::snprintf(b, sizeof b, ", clock %+.1f ppm, resid %.3f ms", v.clock.fit().drift_ppm(),
                          v.clock.residual_ms());
          else
            std::snprintf(b, sizeof b, ", clock offset only");
          line += b;
        }
        for (const Input& in : inputs) {
          const marg_recv::LinkCounters c = in.dec->counters();
          char b[200];
          std::snprintf(b, sizeof b, " | %s: %llu B, crc %u, malformed %u%s", in.name.c_str(),
                        static_cast<unsigned long long>(c.bytes), c.crc_errors, c.malformed,
                        in.ended ? " (ended)" : "");
          line += b;
        }
        for (const BleInput& bl : bles) {
          const marg_recv::LinkCounters c = bl.dec->counters();
          const marg_recv::BleCounters& k = bl.link->counters();
          char b[240];
          std::snprintf(b, sizeof b, " | %s: %s, %llu notifications, %llu B, crc %u, malformed %u, reconnects %llu",
                        bl.name.c_str(), marg_recv::to_string(bl.link->state()),
                        static_cast<unsigned long long>(k.notifications), static_cast<unsigned long long>(c.bytes),
                        c.crc_errors, c.malformed, static_cast<unsigned long long>(k.reconnects));
          line += b;
        }
        std::fprintf(stderr, "%s\n", line.c_str());
      }
    }
  }

  // Summary: totals over links and nodes, as key=value for scripts.
  if (http) {
    http->broadcast("stats", rx.stats_json(links(), Clock::now()));
    http->close_all();
  }
  for (Input& in : inputs)
    if (in.fd >= 0) ::close(in.fd);
  for (int l : listeners) ::close(l);
  for (BleInput& b : bles) {
    b.link->close([&](hal::ConstBytes data) {
      b.dec->feed(data, [&](const marg_recv::Sample& s) { on_sample(s, b.name, Clock::now()); });
    });
    for (const std::string& l : b.link->take_log()) std::fprintf(stderr, "marg-recv: %s: %s\n", b.name.c_str(), l.c_str());
  }
  rx.finish_clocks();
  bool write_ok = rx.close();
  if (live_body) write_ok = live_body->finish() && write_ok;
  marg_recv::LinkCounters t;
  std::vector<marg_recv::LinkCounters> all;
  for (const Input& in : inputs) all.push_back(in.dec->counters());
  for (const BleInput& b : bles) all.push_back(b.dec->counters());
  for (const marg_recv::LinkCounters& c : all) {
    t.bytes += c.bytes;
    t.crc_errors += c.crc_errors;
    t.malformed += c.malformed;
    t.bad_version += c.bad_version;
    t.resyncs += c.resyncs;
    t.skipped_at_start += c.skipped_at_start;
  }
  std::uint32_t gaps = 0, lost = 0, ooo = 0;
  for (const auto& [id, v] : rx.nodes()) {
    const proto::SeqStats& st = v.seq.stats();
    gaps += st.gaps;
    lost += st.lost;
    ooo += st.out_of_order;
    const marg_body::ClockTracker& c = v.clock;
    std::fprintf(stderr,
                 "marg-recv: node %d: frames=%u gaps=%u lost=%u out_of_order=%u last_seq=%u rows=%llu "
                 "skipped_rows=%llu clock_fitted=%d clock_drift_ppm=%.2f clock_resid_ms=%.3f clock_worst_ms=%.3f "
                 "clock_rms_ms=%.3f clock_chunks=%llu clock_resets=%u gaps_marked=%u gap_s=%.3f rec_rows=%llu "
                 "rec_skipped=%llu link=%s\n",
                 id, st.frames, st.gaps, st.lost, st.out_of_order, st.last_seq,
                 static_cast<unsigned long long>(v.rows_written), static_cast<unsigned long long>(v.rows_skipped),
                 c.fitted() ? 1 : 0, c.fit().drift_ppm(), c.residual_ms(), c.worst_ms(), c.rms_ms(),
                 static_cast<unsigned long long>(c.chunks()), c.resets(), v.gaps_marked, v.gap_s,
                 static_cast<unsigned long long>(v.rec_rows), static_cast<unsigned long long>(v.rec_skipped),
                 v.link.c_str());
    for (const auto& g : v.first_gaps)
      std::fprintf(stderr, "marg-recv: node %d: gap %.6f .. %.6f s (receiver clock)\n", id, g[0], g[1]);
  }
  std::fprintf(stderr,
               "marg-recv: stopped (%s): frames=%llu nodes=%zu crc_errors=%u malformed=%u bad_version=%u "
               "resyncs=%u gaps=%u lost=%u out_of_order=%u bytes=%llu skipped_at_start=%u\n",
               reason.c_str(), static_cast<unsigned long long>(rx.frames()), rx.nodes().size(), t.crc_errors,
               t.malformed, t.bad_version, t.resyncs, gaps, lost, ooo, static_cast<unsigned long long>(t.bytes),
               t.skipped_at_start);
  for (const BleInput& b : bles) {
    const marg_recv::BleCounters& k = b.link->counters();
    const marg_recv::LinkCounters c = b.dec->counters();
    std::fprintf(stderr,
                 "marg-recv: %s: state=%s profile=%s notifications=%llu notify_bytes=%llu frames=%u crc_errors=%u "
                 "malformed=%u connects=%llu reconnects=%llu disconnects=%llu failed_attempts=%llu writes=%llu "
                 "write_bytes=%llu write_errors=%llu write_pending=%llu replies=%u\n",
                 b.name.c_str(), marg_recv::to_string(b.link->state()),
                 b.link->pick().profile.empty() ? "-" : b.link->pick().profile.c_str(),
                 static_cast<unsigned long long>(k.notifications), static_cast<unsigned long long>(k.bytes), c.frames,
                 c.crc_errors, c.malformed, static_cast<unsigned long long>(k.connects),
                 static_cast<unsigned long long>(k.reconnects), static_cast<unsigned long long>(k.disconnects),
                 static_cast<unsigned long long>(k.attempts_failed), static_cast<unsigned long long>(k.writes),
                 static_cast<unsigned long long>(k.write_bytes), static_cast<unsigned long long>(k.write_errors),
                 static_cast<unsigned long long>(k.write_queued), c.replies);
    if (!b.link->error().empty()) std::fprintf(stderr, "marg-recv: %s: %s\n", b.name.c_str(), b.link->error().c_str());
  }
  if (live_body) live_body->print_summary();
  if (input_failed) return 1;
  if (!write_ok) {
    std::fprintf(stderr, "marg-recv: writing the recording failed\n");
    return 1;
  }
  return live_body && live_body->refused() ? 3 : 0;
}
