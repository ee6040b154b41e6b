#include "server/store_reader.h"

#include <algorithm>
#include <boost/asio/post.hpp>
#include <string>
#include <utility>

namespace aibo::server {

StoreReader::StoreReader(StoreReaderOptions options)
    : options_(options), pool_(static_cast<size_t>(std::max(2, options.threads))) {}

StoreReader::~StoreReader() { pool_.join(); }

Status StoreReader::Refuse(std::string message) {
  if (options_.refused != nullptr) ++*options_.refused;
  return ResourceExhaustedError(std::move(message));
}

Status StoreReader::Admit(bool is_long) {
  const size_t threads = static_cast<size_t>(std::max(2, options_.threads));
  if (is_long && ++long_pending_ > threads - 1) {
    --long_pending_;
    return Refuse("store reads: " + std::to_string(threads - 1) +
                  " exports run already; try again when one ends");
  }
  if (++pending_ > threads + options_.max_waiting) {
    --pending_;
    if (is_long) --long_pending_;
    return Refuse("store reads: " + std::to_string(options_.max_waiting) +
                  " reads wait already; try again shortly");
  }
  return Status::Ok();
}

Status StoreReader::Queue(Read read, bool is_long) {
  AIBO_RETURN_IF_ERROR(Admit(is_long));
  boost::asio::post(pool_, [this, read = std::move(read), is_long] {
    bool released = false;
    const Release release = [this, is_long, &released] {
      if (released) return;
      released = true;
      if (is_long) --long_pending_;
      --pending_;
    };
    read(release);
    release();
  });
  return Status::Ok();
}

Status StoreReader::Post(Read read) { return Queue(std::move(read), /*is_long=*/false); }

Status StoreReader::PostLong(Read read) {
  return Queue(std::move(read), /*is_long=*/true);
}

}  // namespace aibo::server
