#include "server/net/tcp_rate.h"

// glibc's <netinet/tcp.h> has an older struct tcp_info without the delivery rate.
#include <linux/tcp.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <cstddef>

namespace pm {

uint64_t tcp_delivery_rate(int fd) {
  tcp_info info{};
  socklen_t size = sizeof info;
  if (::getsockopt(fd, IPPROTO_TCP, TCP_INFO, &info, &size) != 0) return 0;
  // An older kernel fills in less of the struct.
  if (size < offsetof(tcp_info, tcpi_delivery_rate) + sizeof info.tcpi_delivery_rate) return 0;
  return info.tcpi_delivery_rate;
}

}  // namespace pm
