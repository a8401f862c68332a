// The kernel's estimate of how fast a TCP connection delivers (Linux TCP_INFO).
#pragma once

#include <cstdint>

namespace pm {

// tcpi_delivery_rate of the connected socket `fd`, in bytes per second: the rate the ACKs of its
// recent bytes came back at (the estimate BBR paces by). 0 while nothing has been acknowledged
// yet, and on a kernel or socket that does not report it.
uint64_t tcp_delivery_rate(int fd);

}  // namespace pm
