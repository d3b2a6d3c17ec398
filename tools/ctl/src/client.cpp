// marg-ctl's link and request matching: see client.hpp.
#include "marg_ctl/client.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <thread>

#include "marg_recv/io.hpp"

namespace marg_ctl {

std::string ReplyText::get(const std::string& key, const std::string& dflt) const {
  for (const auto& [k, v] : fields)
    if (k == key) return v;
  return dflt;
}

bool ReplyText::has(const std::string& key) const {
  for (const auto& kv : fields)
    if (kv.first == key) return true;
  return false;
}

ReplyText split_reply(const std::string& text) {
  ReplyText r;
  std::size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && text[i] == ' ') ++i;
    const std::size_t s = i;
    while (i < text.size() && text[i] != ' ') ++i;
    if (i == s) break;
    const std::string w = text.substr(s, i - s);
    const auto eq = w.find('=');
    if (eq != std::string::npos && eq > 0) {
      r.fields.emplace_back(w.substr(0, eq), w.substr(eq + 1));
    } else if (r.fields.empty()) {
      r.words += (r.words.empty() ? "" : " ") + w;
    }
  }
  return r;
}

namespace {

std::string json_str(const std::string& s) {
  std::string o = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", c);
      o += b;
    } else {
      o += c;
    }
  }
  return o + "\"";
}

/// A number stays a JSON number; anything else a string.
std::string json_value(const std::string& v) {
  if (v.empty()) return "\"\"";
  char* end = nullptr;
  (void)std::strtod(v.c_str(), &end);
  const bool hex = v.size() > 1 && v[0] == '0' && (v[1] == 'x' || v[1] == 'X');
  return (*end == '\0' && !hex && v != "nan" && v != "inf" && v != "-inf") ? v : json_str(v);
}

}  // namespace

std::string reply_json(const proto::Reply& r) {
  const std::string text(r.text, r.len);
  const bool ok = r.reason == proto::Reason::Ok;
  std::string o = "{\"ok\":" + std::string(ok ? "true" : "false") + ",\"req_id\":" + std::to_string(r.req_id) +
                  ",\"node\":" + std::to_string(r.node_id) + ",\"reason\":" + json_str(proto::reason_name(r.reason));
  if (ok) {
    const ReplyText t = split_reply(text);
    o += ",\"command\":" + json_str(t.words) + ",\"fields\":{";
    for (std::size_t i = 0; i < t.fields.size(); ++i)
      o += (i ? "," : "") + json_str(t.fields[i].first) + ":" + json_value(t.fields[i].second);
    o += "}";
  }
  o += ",\"text\":" + json_str(text) + "}";
  return o;
}

Client::Client() {
  // Different runs start at different ids, so a late reply to an earlier run is not taken
  // for this one's.
  next_id_ = static_cast<std::uint16_t>(1 + (::getpid() % 30000) * 2);
}

Client::~Client() {
  if (fd_ >= 0) ::close(fd_);
}

bool Client::open_serial(const std::string& path, unsigned baud, std::string& err) {
  fd_ = marg_recv::open_serial(path, baud, err, true);
  return fd_ >= 0;
}

bool Client::connect_tcp(const std::string& host_port, std::string& err) {
  std::string host, port;
  if (!marg_recv::split_host_port(host_port, "127.0.0.1", host, port)) {
    err = "bad HOST:PORT '" + host_port + "'";
    return false;
  }
  fd_ = marg_recv::tcp_connect(host, port, err);
  return fd_ >= 0;
}

bool Client::listen_tcp(const std::string& host_port, double timeout_s, std::string& err) {
  std::string host, port;
  if (!marg_recv::split_host_port(host_port, "127.0.0.1", host, port)) {
    err = "bad HOST:PORT '" + host_port + "'";
    return false;
  }
  const int l = marg_recv::tcp_listen(host, port, err);
  if (l < 0) return false;
  std::fprintf(stderr, "marg-ctl: listening on %s\n", marg_recv::bound(l).c_str());
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    pollfd p{l, POLLIN, 0};
    if (::poll(&p, 1, 100) > 0) {
      std::string peer;
      fd_ = marg_recv::tcp_accept(l, peer);
      if (fd_ >= 0) break;
    }
  }
  ::close(l);
  if (fd_ < 0) err = "no node connected within the timeout";
  return fd_ >= 0;
}

bool Client::send_all(const std::uint8_t* p, std::size_t n, std::string& err) {
  std::size_t done = 0;
  while (done < n) {
    const ssize_t w = ::write(fd_, p + done, n - done);
    if (w > 0) {
      done += static_cast<std::size_t>(w);
      continue;
    }
    if (w < 0 && errno == EINTR) continue;
    if (w < 0 && errno != EAGAIN) {
      err = std::string("write: ") + std::strerror(errno);
      return false;
    }
    pollfd pf{fd_, POLLOUT, 0};
    if (::poll(&pf, 1, 2000) <= 0) {
      err = "write: link blocked";
      return false;
    }
  }
  return true;
}

bool Client::pump(int wait_ms, std::string& err) {
  pollfd p{fd_, POLLIN, 0};
  const int r = ::poll(&p, 1, wait_ms);
  if (r < 0 && errno != EINTR) {
    err = std::string("poll: ") + std::strerror(errno);
    return false;
  }
  if (r <= 0) return true;
  std::uint8_t buf[4096];
  const ssize_t n = ::read(fd_, buf, sizeof buf);
  if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
    err = n == 0 ? "link closed" : std::string("read: ") + std::strerror(errno);
    return false;
  }
  for (ssize_t i = 0; i < n; ++i) {
    const std::uint8_t b = buf[i];
    if (dec_.push(b)) ++samples_;
    proto::Reply rep;
    if (dec_.take_reply(rep)) replies_.push_back(rep);
    // Lines: text replies (and, in text mode, the sample lines around them).
    if (b == 0u) {
      line_.clear();
    } else if (b == '\n' || b == '\r') {
      if (!line_.empty()) {
        if (proto::parse_reply_line(line_.data(), line_.size(), rep)) replies_.push_back(rep);
        else if (text_) ++samples_;
      }
      line_.clear();
    } else if (line_.size() < 512) {
      line_.push_back(static_cast<char>(b));
    }
  }
  return true;
}

bool Client::request(const std::string& cmd, proto::Reply& out, double timeout_s, std::string& err) {
  if (fd_ < 0) {
    err = "not connected";
    return false;
  }
  const std::uint16_t id = next_id_++;
  if (next_id_ == 0) next_id_ = 1;
  if (cmd.size() > proto::kMaxCommandText) {
    err = "command longer than " + std::to_string(proto::kMaxCommandText) + " characters";
    return false;
  }
  if (text_) {
    const std::string l = std::to_string(id) + " " + cmd + "\n";
    if (!send_all(reinterpret_cast<const std::uint8_t*>(l.data()), l.size(), err)) return false;
  } else {
    std::uint8_t buf[proto::kMaxCommandWire];
    const std::size_t n = proto::encode_command(id, cmd.data(), cmd.size(), hal::Bytes(buf, sizeof buf));
    if (!send_all(buf, n, err)) return false;
  }
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    for (std::size_t i = 0; i < replies_.size(); ++i) {
      if (replies_[i].req_id != id) continue;
      out = replies_[i];
      replies_.erase(replies_.begin(), replies_.begin() + static_cast<std::ptrdiff_t>(i) + 1);
      return true;
    }
    replies_.clear();  // replies to nobody (older ids, bad chunks: id 0)
    const auto now = std::chrono::steady_clock::now();
    if (now >= end) {
      err = "no reply to '" + cmd + "' within " + std::to_string(timeout_s) + " s";
      return false;
    }
    const int ms = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(end - now).count());
    if (!pump(ms < 50 ? ms + 1 : 50, err)) return false;
  }
}

}  // namespace marg_ctl
