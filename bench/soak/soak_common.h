// What every piece of the soak shares: the clock, the v1 protos' namespace,
// this machine's time and load average, and a channel of its own per client
// stream. For bench/soak alone.
#ifndef AIBO_BENCH_SOAK_SOAK_COMMON_H_
#define AIBO_BENCH_SOAK_SOAK_COMMON_H_

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

namespace aibo::v1 {}

namespace aibo::soak {

namespace v1 = aibo::v1;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

// Microseconds since the epoch on the system clock (aibod's event stamps).
int64_t NowMicros();

// /proc/loadavg's three figures, "1.00 2.00 3.00".
std::string LoadAverage();

// Every client stream gets its own TCP connection, as separate dashboards do.
std::shared_ptr<grpc::Channel> OwnChannel(const std::string& address);

// KiB as MiB.
inline double Mib(long kib) { return static_cast<double>(kib) / 1024.0; }

}  // namespace aibo::soak

#endif  // AIBO_BENCH_SOAK_SOAK_COMMON_H_
