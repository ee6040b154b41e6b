// StoreReader: the threads that viewers' reads of the experience store run on
// (Policy.ListEpisodes, GetEpisode, ListAmbiguities, Control.Export), off the
// brain's strand and off gRPC's threads. Each read goes through the store's
// read-only SQLite connections (storage/detail/reads.h; the database is in
// WAL mode, so they read committed data while the writer thread writes), so
// readers neither wait for the learner nor make it, or GetStatus, wait.
//
// Bounded: at most `max_waiting` reads wait for a thread; past that Post
// answers RESOURCE_EXHAUSTED, so a flood of viewers costs a refusal, not
// memory. A long read (an export, which holds its thread while the client
// takes its chunks) may use all threads but one, so short reads always get a
// thread.
//
// Thread-safe: Post and PostLong from any thread. The destructor waits for
// every queued and running read; a long read must end by then (an export
// ends once its call is cancelled, as the server's shutdown does).
#ifndef AIBO_SERVER_STORE_READER_H_
#define AIBO_SERVER_STORE_READER_H_

#include <atomic>
#include <boost/asio/thread_pool.hpp>
#include <cstddef>
#include <cstdint>
#include <functional>

#include "common/status.h"

namespace aibo::server {

struct StoreReaderOptions {
  int threads = 3;          // >= 2: one stays free of long reads
  size_t max_waiting = 64;  // reads queued behind the running ones
  // Counts every read refused at a limit; null: not counted. Must outlive
  // the reader.
  std::atomic<uint64_t>* refused = nullptr;
};

class StoreReader {
 public:
  explicit StoreReader(StoreReaderOptions options = {});
  ~StoreReader();
  StoreReader(const StoreReader&) = delete;
  StoreReader& operator=(const StoreReader&) = delete;

  // Gives a read's place in the limits back; a second call does nothing. A
  // read calls it once it has its answer and before it sends it, so a client
  // that asks again the moment it has the answer finds its place free (not
  // refused by its own read that is still returning). A read that does not
  // call it is released when it returns. Valid only while the read runs.
  using Release = std::function<void()>;
  using Read = std::function<void(const Release& release)>;

  // Queues `read` for a reader thread. RESOURCE_EXHAUSTED naming the limit
  // when max_waiting reads are queued already (`read` is then dropped).
  Status Post(Read read);
  // As Post, for a read that holds its thread for long: RESOURCE_EXHAUSTED
  // also when threads-1 long reads are queued or running.
  Status PostLong(Read read);

  // Reads queued or running and not released now.
  size_t pending() const { return pending_.load(); }

 private:
  // Counts `read` in (or refuses it) and posts it to the pool.
  Status Queue(Read read, bool is_long);
  Status Admit(bool is_long);
  // Counts a refusal and returns it.
  Status Refuse(std::string message);

  const StoreReaderOptions options_;
  boost::asio::thread_pool pool_;
  std::atomic<size_t> pending_{0};
  std::atomic<size_t> long_pending_{0};
};

}  // namespace aibo::server

#endif  // AIBO_SERVER_STORE_READER_H_
