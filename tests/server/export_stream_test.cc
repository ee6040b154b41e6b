// ExportStream and StoreReader over real gRPC on loopback: an export is
// written as the client takes it (a client that reads nothing stops the
// writer after a few chunks, where the whole export used to be built first),
// it arrives whole and in order, a client that goes away frees the reader
// thread, and the reader's bounds answer RESOURCE_EXHAUSTED.
#include "server/export_stream.h"

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <future>
#include <iostream>
#include <memory>
#include <string>
#include <thread>

#include "aibo/v1/control.grpc.pb.h"
#include "server/store_reader.h"

namespace aibo::server {
namespace {

namespace v1 = aibo::v1;
using std::chrono::milliseconds;

constexpr size_t kLine = 1000;
constexpr size_t kLines = 65536;
constexpr size_t kTotal = kLine * kLines;  // far beyond any socket and HTTP/2 window

// Line i of the fake export: its number, padded.
std::string Line(size_t i) {
  std::string line = std::to_string(i);
  line.resize(kLine - 1, '.');
  return line + "\n";
}

// A Control service whose Export writes kTotal bytes of numbered lines, as
// a store export writes records, counting how far it got.
class FakeExportService final : public v1::Control::CallbackService {
 public:
  grpc::ServerWriteReactor<v1::ExportChunk>* Export(grpc::CallbackServerContext*,
                                                    const v1::ExportRequest*) override {
    auto* stream = new ExportStream();
    ExportFn fn = [this](std::string_view, std::ostream* out) -> Status {
      for (size_t i = 0; i < kLines; ++i) {
        if (!out->good()) return UnavailableError("export stream failed");
        *out << Line(i);
        written += kLine;
      }
      return Status::Ok();
    };
    Status queued = reader.PostLong([stream, fn](const StoreReader::Release& release) {
      stream->Produce(fn, "jsonl", release);
    });
    if (!queued.ok())
      stream->Fail(grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED, ""));
    return stream;
  }

  std::atomic<size_t> written{0};
  StoreReader reader;
};

class ExportStreamTest : public ::testing::Test {
 protected:
  void SetUp() override {
    grpc::ServerBuilder builder;
    int port = 0;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    builder.RegisterService(&service_);
    server_ = builder.BuildAndStart();
    ASSERT_GT(port, 0);
    stub_ = v1::Control::NewStub(grpc::CreateChannel("127.0.0.1:" + std::to_string(port),
                                                     grpc::InsecureChannelCredentials()));
  }
  void TearDown() override { server_->Shutdown(); }

  // Waits (bounded) until the writer stops advancing; what it wrote by then.
  size_t WrittenOnceStalled() {
    size_t last = service_.written.load();
    for (int i = 0; i < 100; ++i) {
      std::this_thread::sleep_for(milliseconds(100));
      const size_t now = service_.written.load();
      if (now == last && i >= 3) break;
      last = now;
    }
    return last;
  }

  FakeExportService service_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<v1::Control::Stub> stub_;
};

TEST_F(ExportStreamTest, TheExportIsWrittenAsTheClientTakesItAndArrivesWhole) {
  grpc::ClientContext ctx;
  auto reader = stub_->Export(&ctx, {});
  v1::ExportChunk chunk;
  ASSERT_TRUE(reader->Read(&chunk));
  // The client takes nothing more: the writer stops long before the end.
  const size_t stalled = WrittenOnceStalled();
  std::cout << "a client that reads nothing held the export at " << stalled << " of "
            << kTotal << " bytes\n";
  EXPECT_LT(stalled, kTotal / 2) << "the export was written ahead of the client";

  std::string got = chunk.data();
  size_t chunks = 1;
  bool sizes_ok = chunk.data().size() == ExportStream::kChunkBytes;
  while (reader->Read(&chunk)) {
    ++chunks;
    got += chunk.data();
    if (got.size() < kTotal) sizes_ok &= chunk.data().size() == ExportStream::kChunkBytes;
  }
  ASSERT_TRUE(reader->Finish().ok());
  EXPECT_TRUE(sizes_ok) << "every chunk but the last is whole";
  ASSERT_EQ(got.size(), kTotal);
  EXPECT_EQ(chunks, (kTotal + ExportStream::kChunkBytes - 1) / ExportStream::kChunkBytes);
  bool in_order = true;
  for (size_t i = 0; i < kLines && in_order; i += 997)
    in_order = got.compare(i * kLine, kLine, Line(i)) == 0;
  EXPECT_TRUE(in_order);
}

TEST_F(ExportStreamTest, AClientThatGoesAwayFreesTheReaderThread) {
  {
    grpc::ClientContext ctx;
    auto reader = stub_->Export(&ctx, {});
    v1::ExportChunk chunk;
    ASSERT_TRUE(reader->Read(&chunk));
    ctx.TryCancel();
    (void)reader->Finish();
  }
  for (int i = 0; i < 200 && service_.reader.pending() > 0; ++i)
    std::this_thread::sleep_for(milliseconds(50));
  EXPECT_EQ(service_.reader.pending(), 0u) << "the export still holds its thread";
  EXPECT_LT(service_.written.load(), kTotal);
}

TEST(StoreReaderTest, LongReadsLeaveAThreadAndWaitingReadsAreBounded) {
  std::atomic<uint64_t> refused{0};
  StoreReader reader({.threads = 2, .max_waiting = 2, .refused = &refused});
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  auto hold = [released](const StoreReader::Release&) { released.wait(); };
  ASSERT_TRUE(reader.PostLong(hold).ok());
  Status second_long = reader.PostLong(hold);
  EXPECT_EQ(second_long.code(), StatusCode::kResourceExhausted);
  EXPECT_NE(second_long.message().find("exports"), std::string::npos)
      << second_long.message();
  // One thread is free for short reads, and two more may wait.
  ASSERT_TRUE(reader.Post(hold).ok());
  ASSERT_TRUE(reader.Post(hold).ok());
  ASSERT_TRUE(reader.Post(hold).ok());
  Status full = reader.Post(hold);
  EXPECT_EQ(full.code(), StatusCode::kResourceExhausted);
  EXPECT_NE(full.message().find("wait"), std::string::npos) << full.message();
  EXPECT_EQ(refused.load(), 2u) << "each refusal is counted";
  release.set_value();
  for (int i = 0; i < 200 && reader.pending() > 0; ++i)
    std::this_thread::sleep_for(milliseconds(10));
  EXPECT_EQ(reader.pending(), 0u);
  EXPECT_TRUE(reader.Post([](const StoreReader::Release&) {}).ok());
}

// A read that has its answer gives its place back before it sends it: the
// client's next read, asked the moment the answer arrives, is not refused by
// the read still returning on its thread.
TEST(StoreReaderTest, AReadThatReleasesItsPlaceLeavesItToTheNext) {
  StoreReader reader({.threads = 2, .max_waiting = 0});
  std::promise<void> release_first;
  std::shared_future<void> first_may_return = release_first.get_future().share();
  std::promise<void> answered;
  ASSERT_TRUE(
      reader
          .PostLong([&answered, first_may_return](const StoreReader::Release& release) {
            release();
            release();  // a second call does nothing
            answered.set_value();
            first_may_return.wait();
          })
          .ok());
  answered.get_future().wait();
  EXPECT_EQ(reader.pending(), 0u);
  std::promise<void> second_ran;
  Status second = reader.PostLong(
      [&second_ran](const StoreReader::Release&) { second_ran.set_value(); });
  EXPECT_TRUE(second.ok()) << second.ToString();
  // The first still holds its thread; the second runs on the other.
  if (second.ok()) second_ran.get_future().wait();
  release_first.set_value();
}

}  // namespace
}  // namespace aibo::server
