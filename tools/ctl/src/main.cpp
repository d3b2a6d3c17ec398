// marg-ctl: sends commands to a node (docs/protocol.md section 11) over a serial device,
// pty or TCP and prints the replies; guided terminal flows for the calibrations with live
// progress; --json for scripts.
//
//   marg-ctl (--serial PATH [--baud N] | --tcp HOST:PORT | --listen HOST:PORT)
//            [--text] [--json] [--timeout S] [--store] [--max-time S] (COMMAND... | --send CAL.json)
//   COMMAND: any node command ("info", "decimate 4", "cal mag status", ...), or a guided
//   flow: "cal mag" (turn the board until covered), "cal acc" (six faces), "cal gyro [S]";
//   "-" reads one command per line from stdin (the link stays open between them).
// Exit status: 0 acknowledged, 1 refused (nack) or a calibration refused, 2 usage, 3 link
// or timeout.
#include <poll.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "marg_ctl/client.hpp"
#include "marg_ctl/send.hpp"

namespace {

struct Options {
  std::string serial, tcp, listen, send;
  unsigned baud = 115200;
  bool text = false, json = false, store = false;
  double timeout_s = 5.0;
  double max_time_s = 300.0;
  std::vector<std::string> words;
};

int usage() {
  std::fprintf(stderr,
               "usage: marg-ctl (--serial PATH [--baud N] | --tcp HOST:PORT | --listen HOST:PORT)\n"
               "                [--text] [--json] [--timeout S] [--store] [--max-time S] (COMMAND... | --send CAL.json)\n"
               "  COMMAND     a node command: info, stream on|off, decimate N, raw on|off, bias on|off,\n"
               "              id N, cal gyro [S], cal mag start|stop|status, cal acc start|stop|status,\n"
               "              cal store|erase|load, tare [reset | W X Y Z], time set US | time get,\n"
               "              counters, reboot (docs/protocol.md section 11)\n"
               "              guided: 'cal mag' (turn the board until the sphere is covered),\n"
               "              'cal acc' (six still faces), 'cal gyro [S]' (hold still)\n"
               "              '-': one command per line from stdin, on one open link\n"
               "  --serial    a tty or pty (raw 8N1 at --baud, default 115200); --tcp connects;\n"
               "              --listen waits for a node (node-sim --tcp) to connect\n"
               "  --send      load a calibration file (marg-calibrate --out; docs/calibration.md) into the\n"
               "              node with 'cal set' commands, its parts with status ok; --store keeps it\n"
               "  --text      send text lines instead of command frames\n"
               "  --json      one JSON object per reply on stdout\n"
               "  --timeout   seconds to wait for a reply (default 5)\n"
               "  --store     guided flows: store the result on the node without asking\n"
               "  --max-time  guided flows: give up after this many seconds (default 300)\n");
  return 2;
}

bool parse_args(int argc, char** argv, Options& o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string& dst) {
      if (i + 1 >= argc) return false;
      dst = argv[++i];
      return true;
    };
    auto number = [&](double& dst) {
      std::string v;
      if (!value(v)) return false;
      char* end = nullptr;
      dst = std::strtod(v.c_str(), &end);
      return end != v.c_str() && *end == '\0' && dst > 0.0;
    };
    std::string v;
    double d = 0;
    if (a == "--serial") { if (!value(o.serial)) return false; }
    else if (a == "--tcp") { if (!value(o.tcp)) return false; }
    else if (a == "--listen") { if (!value(o.listen)) return false; }
    else if (a == "--send") { if (!value(o.send)) return false; }
    else if (a == "--baud") {
      if (!number(d)) return false;
      o.baud = static_cast<unsigned>(d);
    } else if (a == "--text") { o.text = true; }
    else if (a == "--json") { o.json = true; }
    else if (a == "--store") { o.store = true; }
    else if (a == "--timeout") { if (!number(o.timeout_s)) return false; }
    else if (a == "--max-time") { if (!number(o.max_time_s)) return false; }
    else if (a.rfind("--", 0) == 0) { return false; }
    else { o.words.push_back(a); }
  }
  const int links = !o.serial.empty() + !o.tcp.empty() + !o.listen.empty();
  return links == 1 && (o.words.empty() != o.send.empty());
}

std::string join(const std::vector<std::string>& w) {
  std::string s;
  for (const auto& x : w) s += (s.empty() ? "" : " ") + x;
  return s;
}

class Ctl {
 public:
  Ctl(marg_ctl::Client& c, const Options& o) : c_(c), o_(o) {}

  /// Sends, prints (line or JSON); 0 ack, 1 nack, 3 link/timeout.
  int run(const std::string& cmd, proto::Reply& r, double timeout_s, bool print = true) {
    std::string err;
    if (!c_.request(cmd, r, timeout_s, err)) {
      std::fprintf(stderr, "marg-ctl: %s\n", err.c_str());
      return 3;
    }
    if (print) show(r);
    return r.reason == proto::Reason::Ok ? 0 : 1;
  }

  void show(const proto::Reply& r) const {
    if (o_.json) {
      std::printf("%s\n", marg_ctl::reply_json(r).c_str());
    } else {
      char line[proto::kMaxReplyText + 32];
      (void)proto::format_reply_line(r, line, sizeof line);
      std::fputs(line, stdout);
    }
    std::fflush(stdout);
  }

  /// Progress on the terminal (stderr, rewritten in place when it is a tty).
  void progress(const std::string& s) const {
    if (o_.json) return;
    if (::isatty(STDERR_FILENO)) std::fprintf(stderr, "\r\033[K%s", s.c_str());
    else std::fprintf(stderr, "%s\n", s.c_str());
  }
  void end_progress() const {
    if (!o_.json && ::isatty(STDERR_FILENO)) std::fputc('\n', stderr);
  }

  /// true when the user pressed Enter (stdin a terminal or a pipe with a line).
  static bool enter_pressed(int wait_ms) {
    pollfd p{STDIN_FILENO, POLLIN, 0};
    if (::poll(&p, 1, wait_ms) <= 0) return false;
    char buf[256];
    return ::read(STDIN_FILENO, buf, sizeof buf) > 0;
  }

  bool ask_store() const {
    if (o_.store) return true;
    if (!::isatty(STDIN_FILENO)) return false;
    std::fprintf(stderr, "Store this calibration on the node? [y/N] ");
    char buf[16] = {};
    if (std::fgets(buf, sizeof buf, stdin) == nullptr) return false;
    return buf[0] == 'y' || buf[0] == 'Y';
  }

  int store() {
    proto::Reply r;
    return run("cal store", r, o_.timeout_s);
  }

  /// A command or a guided flow, by its words.
  int dispatch(const std::vector<std::string>& words) {
    const std::string cmd = join(words);
    if (cmd == "cal mag") return mag();
    if (cmd == "cal acc") return acc();
    if (words.size() >= 2 && words[0] == "cal" && words[1] == "gyro" && words.size() <= 3)
      return gyro(words.size() == 3 ? words[2] : "");
    proto::Reply r;
    return run(cmd, r, o_.timeout_s);
  }

  int gyro(const std::string& seconds) {
    const double s = seconds.empty() ? 2.0 : std::strtod(seconds.c_str(), nullptr);
    progress("Hold the board still for " + std::to_string(s).substr(0, 4) + " s ...");
    proto::Reply r;
    const int rc = run(seconds.empty() ? "cal gyro" : "cal gyro " + seconds, r, s + o_.timeout_s);
    end_progress();
    if (rc == 0 && ask_store()) return store();
    return rc;
  }

  int mag() {
    proto::Reply r;
    int rc = run("cal mag start", r, o_.timeout_s, o_.json);
    if (rc != 0) {
      if (!o_.json) show(r);
      return rc;
    }
    if (!o_.json)
      std::fprintf(stderr, "Turn the board slowly through every direction (a figure eight, then roll it);\n"
                           "press Enter to finish early.\n");
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(o_.max_time_s);
    bool ready = false;
    while (std::chrono::steady_clock::now() < end) {
      rc = run("cal mag status", r, o_.timeout_s, o_.json);
      if (rc != 0) break;
      const marg_ctl::ReplyText t = marg_ctl::split_reply(r.text);
      ready = t.get("ready") == "1";
      const std::string missing = t.get("missing");
      progress("coverage " + t.get("coverage_pct", "?") + "%  points " + t.get("points", "?") +
               (missing.empty() || missing == "none" ? "" : "  missing: " + missing) +
               (ready ? "  [enough: stopping]" : ""));
      if (ready) break;
      if (enter_pressed(500)) break;
    }
    end_progress();
    rc = run("cal mag stop", r, o_.timeout_s);
    if (rc != 0) return rc;
    return ask_store() ? store() : 0;
  }

  int acc() {
    proto::Reply r;
    int rc = run("cal acc start", r, o_.timeout_s, o_.json);
    if (rc != 0) {
      if (!o_.json) show(r);
      return rc;
    }
    if (!o_.json)
      std::fprintf(stderr, "Lay the board still on each of its six faces in turn, about 2 s each\n"
                           "(the node finds the still poses itself); press Enter to finish early.\n");
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(o_.max_time_s);
    std::string shown_poses;
    while (std::chrono::steady_clock::now() < end) {
      rc = run("cal acc status", r, o_.timeout_s, o_.json);
      if (rc != 0) break;
      const marg_ctl::ReplyText t = marg_ctl::split_reply(r.text);
      const std::string missing = t.get("missing");
      progress("poses " + t.get("poses", "?") + "  faces " + t.get("faces", "?") +
               (missing.empty() || missing == "none" ? "" : "  next: one of " + missing + " up") +
               "  (last block: " + t.get("last", "?") + ")");
      if (t.get("ready") == "1") break;
      if (enter_pressed(500)) break;
    }
    end_progress();
    rc = run("cal acc stop", r, o_.timeout_s);
    if (rc != 0) return rc;
    return ask_store() ? store() : 0;
  }

 private:
  marg_ctl::Client& c_;
  const Options& o_;
};

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (!parse_args(argc, argv, o)) return usage();
  marg_ctl::Client client;
  client.set_text(o.text);
  std::string err;
  bool ok = false;
  if (!o.serial.empty()) ok = client.open_serial(o.serial, o.baud, err);
  else if (!o.tcp.empty()) ok = client.connect_tcp(o.tcp, err);
  else ok = client.listen_tcp(o.listen, o.max_time_s, err);
  if (!ok) {
    std::fprintf(stderr, "marg-ctl: %s\n", err.c_str());
    return 3;
  }
  Ctl ctl(client, o);
  if (!o.send.empty()) {
    std::vector<std::string> cmds;
    if (!marg_ctl::calibration_commands(o.send, cmds, err)) {
      std::fprintf(stderr, "marg-ctl: --send %s\n", err.c_str());
      return 2;
    }
    if (o.store) cmds.push_back("cal store");
    for (const std::string& c : cmds) {
      proto::Reply r;
      const int rc = ctl.run(c, r, o.timeout_s);
      if (rc != 0) return rc;  // the first refusal stops: the node keeps what was set so far
    }
    return 0;
  }
  if (o.words.size() == 1 && o.words[0] == "-") {
    // A session: every line a command; 1 if any was refused, 3 at the first link failure.
    int worst = 0;
    char buf[512];
    while (std::fgets(buf, sizeof buf, stdin) != nullptr) {
      std::vector<std::string> w;
      std::string cur;
      for (const char* p = buf; *p != '\0'; ++p) {
        if (*p == '#') break;
        if (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r') {
          if (!cur.empty()) w.push_back(cur);
          cur.clear();
        } else {
          cur += *p;
        }
      }
      if (!cur.empty()) w.push_back(cur);
      if (w.empty()) continue;
      const int rc = ctl.dispatch(w);
      if (rc == 3) return rc;
      if (rc > worst) worst = rc;
    }
    return worst;
  }
  return ctl.dispatch(o.words);
}
