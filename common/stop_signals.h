// The one signal-mask set-up of every program that stops on a signal: it blocks
// SIGINT and SIGTERM (and SIGHUP, for aibod's reload) in the calling thread and
// returns the set for sigwait. Threads inherit the mask, so call it first in
// main(), before anything can start a thread (gRPC and SDL start their own), or
// a signal may land on a thread with the default action and kill the process.
#ifndef AIBO_COMMON_STOP_SIGNALS_H_
#define AIBO_COMMON_STOP_SIGNALS_H_

#include <pthread.h>
#include <signal.h>

namespace aibo {

enum class Hangup { kDefault, kTake };

inline sigset_t BlockStopSignals(Hangup hangup = Hangup::kDefault) {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  if (hangup == Hangup::kTake) sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  return signals;
}

}  // namespace aibo

#endif  // AIBO_COMMON_STOP_SIGNALS_H_
