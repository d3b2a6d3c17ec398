// marg-recv's inputs at the file-descriptor level: a serial device or pty put into raw mode
// (also /dev/rfcomm*; a regular file or stdin read as is), TCP listen / accept / connect.
// All descriptors are non-blocking and close-on-exec.
#pragma once

#include <string>

namespace marg_recv {

/// "-" is stdin. A tty is set raw 8N1 at baud (ignored for a pty's line, harmless).
/// read_write: opened for writing too (marg-ctl sends commands on it).
[[nodiscard]] int open_serial(const std::string& path, unsigned baud, std::string& err, bool read_write = false);
/// Listening socket on host:port (port 0: the kernel picks; bound() tells which).
[[nodiscard]] int tcp_listen(const std::string& host, const std::string& port, std::string& err);
/// Connected socket (the connect itself blocks briefly on loopback/LAN).
[[nodiscard]] int tcp_connect(const std::string& host, const std::string& port, std::string& err);
/// Accepts one pending connection; peer gets "host:port"; -1 when none.
[[nodiscard]] int tcp_accept(int listen_fd, std::string& peer);
/// "host:port" a socket is bound to.
[[nodiscard]] std::string bound(int fd);
/// Splits "HOST:PORT" or "PORT" (host then default_host); false when malformed.
[[nodiscard]] bool split_host_port(const std::string& s, const std::string& default_host, std::string& host,
                                   std::string& port);

}  // namespace marg_recv
