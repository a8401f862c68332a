// Whole streams sent from the model's stream image (server/net/stream_image.h): the same
// frames, bytes and end message as the frame-by-frame path, shaped streams left to that path,
// and control messages, pings and a full socket handled at frame boundaries.
#include <gtest/gtest.h>

#include <thread>

#include "server/net/model.h"
#include "server/net/stream_image.h"
#include "server_fixture.h"

namespace pm {
namespace {

using test::json;
using test::ServerModels;
using test::StreamResult;
using test::WsClient;

// The image's frames, parsed as a client would: {opcode, payload}.
std::vector<std::pair<int, std::string>> parse_frames(const StreamImage& image) {
  std::vector<std::pair<int, std::string>> out;
  const uint8_t* p = image.bytes.data();
  const uint8_t* end = p + image.size();
  while (p + 2 <= end) {
    const int opcode = p[0] & 0x0f;
    EXPECT_EQ(p[0] & 0xf0, 0x80);  // FIN, no RSV bits
    EXPECT_EQ(p[1] & 0x80, 0);     // not masked
    uint64_t len = p[1] & 0x7f;
    p += 2;
    const int extra = len == 126 ? 2 : len == 127 ? 8 : 0;
    if (extra) {
      len = 0;
      for (int i = 0; i < extra; ++i) len = (len << 8) | *p++;
    }
    if (uint64_t(end - p) < len) {
      ADD_FAILURE() << "frame runs past the image";
      break;
    }
    out.emplace_back(opcode, std::string(reinterpret_cast<const char*>(p), len));
    p += len;
  }
  EXPECT_EQ(p, end);
  return out;
}

TEST(StreamImageTest, FramesAreTheModelThenTheEndMessage) {
  for (uint64_t max_frame : {uint64_t(0), uint64_t(4096), uint64_t(256000)}) {
    for (const char* id : {"cube", "bunny"}) {
      const test::TestModel& m = ServerModels::get()[id];
      Result<std::shared_ptr<const Model>> model = index_model(id, "x.pm", m.bytes, false, max_frame);
      ASSERT_TRUE(model) << model.status().message();
      const StreamImage* image = (*model)->image.get();
      ASSERT_NE(image, nullptr);
      EXPECT_EQ(image->max_frame_bytes, max_frame);
      const auto frames = parse_frames(*image);
      ASSERT_EQ(frames.size(), image->frames.size() + 1) << id;
      std::string joined;
      for (size_t i = 0; i < image->frames.size(); ++i) {
        EXPECT_EQ(frames[i].first, 2) << id << " frame " << i;
        EXPECT_EQ(frames[i].second.size(), image->frames[i].payload);
        joined += frames[i].second;
      }
      EXPECT_EQ(joined, std::string(m.bytes.begin(), m.bytes.end())) << id;
      // With frames of whole units grouped, the opening frame is signature + HEAD + BASE: the
      // base mesh after one frame (one unit per frame: signature + HEAD alone).
      if (max_frame > 0) {
        EXPECT_EQ(image->frames[0].payload, m.batch_offset(0)) << id;
      } else {
        EXPECT_LT(image->frames[0].payload, m.batch_offset(0)) << id;
      }
      EXPECT_EQ(frames.back().first, 1);
      const json end = json::parse(frames.back().second);
      EXPECT_EQ(end["type"], "end");
      EXPECT_EQ(end["reason"], "complete");
      EXPECT_EQ(end["bytes_sent"], m.bytes.size());
      EXPECT_EQ(end["batches_sent"], m.header.batch_count);
      EXPECT_EQ(end["next_batch"], m.header.batch_count);
      // A session may stop at the end of any frame, and only there.
      uint64_t start = 0;
      for (const StreamImage::Frame& f : image->frames) {
        EXPECT_EQ(image->boundary_after(start + 1), f.image_end);
        EXPECT_EQ(image->boundary_after(f.image_end), f.image_end);
        start = f.image_end;
      }
      EXPECT_EQ(image->boundary_after(start + 1), image->size());
    }
  }
  // Without the frame plan asked for, no image.
  Result<std::shared_ptr<const Model>> plain = index_model("cube", "x.pm", ServerModels::get()["cube"].bytes);
  ASSERT_TRUE(plain);
  EXPECT_EQ((*plain)->image, nullptr);
}

// frame_time of a second: any loopback link carries a whole frame in it, so every stream after
// the first on a connection (the first has no delivery-rate estimate yet) gets the image.
std::unique_ptr<Server> start_with(uint64_t max_frame, SendfileMode mode = SendfileMode::kOn) {
  ServerOptions o = test::test_options(ServerModels::get().dir());
  o.max_frame_bytes = max_frame;
  o.frame_time = std::chrono::seconds(1);
  o.sendfile = mode;
  return test::start_server(o);
}

uint64_t image_streams(const Server& s) { return s.metrics().streams_image_total.load(); }

// One stream of a keep_open connection, to its end; `message` starts it (empty: the first).
StreamResult next_stream(WsClient& c, const std::string& message) {
  if (!message.empty()) c.send_text(message);
  StreamResult r;
  c.read_all(r, [](WsClient&, bool binary, const std::string& msg) {
    return binary || json::parse(msg).value("type", "") != "end";
  });
  return r;
}

TEST(WsImageTest, StreamsAfterTheFirstAreTheImageWithItsFrames) {
  for (uint64_t max_frame : {uint64_t(0), uint64_t(4096), uint64_t(256000)}) {
    std::unique_ptr<Server> server = start_with(max_frame);
    ASSERT_TRUE(server);
    const test::TestModel& m = ServerModels::get()["bunny"];
    Result<std::shared_ptr<const Model>> model = index_model("bunny", "x.pm", m.bytes, false, max_frame);
    ASSERT_TRUE(model && (*model)->image);
    std::vector<size_t> image_frames;
    for (const StreamImage::Frame& f : (*model)->image->frames) image_frames.push_back(f.payload);
    WsClient c(server->port());
    ASSERT_EQ(c.handshake("/v1/stream/bunny?keep_open=1"), 101);
    const StreamResult first = next_stream(c, "");
    EXPECT_EQ(first.bytes, m.bytes);
    for (int i = 0; i < 3; ++i) {
      const StreamResult r = next_stream(c, R"({"type":"stream"})");
      EXPECT_EQ(r.bytes, m.bytes) << max_frame;
      EXPECT_EQ(r.frame_sizes, image_frames) << max_frame;
      EXPECT_EQ(r.end, first.end) << max_frame;
      EXPECT_EQ(r.hello["rate"], 0);
    }
    // Booked when the server's write completes, which may be after the client read the end.
    EXPECT_TRUE(test::eventually([&] { return image_streams(*server) >= 3; })) << max_frame;
    EXPECT_TRUE(test::eventually([&] { return server->metrics().streams_completed_total.load() == 4; }));
    EXPECT_EQ(server->metrics().bytes_sent_total.load(), 4 * m.bytes.size());
    EXPECT_EQ(server->metrics().sendfile_bytes_total.load(), 4 * m.bytes.size());
    EXPECT_EQ(server->metrics().batches_sent_total.load(), 4u * m.header.batch_count);
    EXPECT_EQ(server->metrics().base_latency_seconds.count(), 4u);
  }
}

TEST(WsImageTest, ShapedStreamsGoFrameByFrame) {
  std::unique_ptr<Server> server = start_with(4096);
  ASSERT_TRUE(server);
  const test::TestModel& m = ServerModels::get()["sphere"];
  char sum[12];
  std::snprintf(sum, sizeof sum, "%08x", m.header.finest_checksum);
  const std::vector<std::string> shaped = {
      R"({"type":"stream","rate":50000000})", R"({"type":"stream","max_faces":200})",
      R"({"type":"stream","max_bytes":3000})", R"({"type":"stream","max_error":1e9})",
      std::string(R"({"type":"stream","from_batch":1,"checksum":")") + sum + "\"}"};
  WsClient c(server->port());
  ASSERT_EQ(c.handshake("/v1/stream/sphere?keep_open=1"), 101);
  next_stream(c, "");
  for (const std::string& message : shaped) {
    const uint64_t images = image_streams(*server);
    EXPECT_EQ(next_stream(c, R"({"type":"stream"})").bytes, m.bytes);
    ASSERT_TRUE(test::eventually([&] { return image_streams(*server) == images + 1; })) << message;
    const StreamResult r = next_stream(c, message);
    EXPECT_FALSE(r.end.is_null()) << message;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    EXPECT_EQ(image_streams(*server), images + 1) << message;
  }
  EXPECT_GE(image_streams(*server), shaped.size());  // the plain streams between them
}

// A reader with tiny buffers stalls the image inside its first frames: what it sends then
// acts at the end of the frame in progress, and pings are answered between frames.
struct StalledClient {
  explicit StalledClient(uint16_t port, const std::string& target) {
    ws.next_layer().open(test::tcp::v4());
    ws.next_layer().set_option(test::net::socket_base::receive_buffer_size(2048));
    ws.next_layer().connect({test::net::ip::make_address("127.0.0.1"), port});
    test::set_socket_timeout(ws.next_layer(), 10);
    ws.read_message_max(64u << 20);
    ws.control_callback([this](test::websocket::frame_type kind, test::beast::string_view) {
      if (kind == test::websocket::frame_type::pong) ++pongs;
    });
    // The first stream of the connection is read whole; the second, the image, stalls.
    ws.handshake("127.0.0.1", target + "?keep_open=1");
    StreamResult first;
    EXPECT_TRUE(read_to_end(first));
    send(R"({"type":"stream"})");
  }
  void send(const std::string& text) {
    ws.text(true);
    ws.write(test::net::buffer(text));
  }
  // Reads to the end message; false if the connection ended first.
  bool read_to_end(StreamResult& r) {
    for (;;) {
      test::beast::flat_buffer buf;
      test::beast::error_code ec;
      ws.read(buf, ec);
      if (ec) return false;
      const std::string msg = test::beast::buffers_to_string(buf.data());
      if (ws.got_binary()) {
        r.bytes.insert(r.bytes.end(), msg.begin(), msg.end());
        r.frame_sizes.push_back(msg.size());
        continue;
      }
      const json j = json::parse(msg);
      if (j["type"] == "hello") r.hello = j;
      if (j["type"] == "end") {
        r.end = j;
        return true;
      }
    }
  }
  test::net::io_context ioc;
  test::websocket::stream<test::tcp::socket> ws{ioc};
  int pongs = 0;
};

// A model large enough (about 200 kB) that small socket buffers stall its image for sure.
struct BigModel {
  static const BigModel& get() {
    static const BigModel model;
    return model;
  }
  BigModel() {
    m.bytes = test::make_pm_bytes(test::uv_sphere(160, 200));
    DecodeInfo info;
    EXPECT_TRUE(decode_pm(m.bytes.data(), m.bytes.size(), &info));
    m.header = info.header;
    m.chunks = info.chunks;
    test::write_file(dir.path() / "big.pm", m.bytes);
  }
  test::TempDir dir{"image-big"};
  test::TestModel m;
};

std::unique_ptr<Server> start_small_buffers() {
  ServerOptions o = test::test_options(BigModel::get().dir.str());
  o.max_frame_bytes = 4096;
  o.frame_time = std::chrono::seconds(1);
  o.sendfile = SendfileMode::kOn;
  o.send_buffer = 4096;
  return test::start_server(o);
}

// The stream went out in whole chunks up to a frame boundary of the image.
void expect_chunk_prefix(const test::TestModel& m, const StreamResult& r) {
  ASSERT_LE(r.bytes.size(), m.bytes.size());
  EXPECT_TRUE(std::equal(r.bytes.begin(), r.bytes.end(), m.bytes.begin()));
  bool at_boundary = r.bytes.size() == m.batch_offset(0);
  for (uint32_t k = 0; k <= m.header.batch_count; ++k) at_boundary |= r.bytes.size() == m.batch_offset(k);
  EXPECT_TRUE(at_boundary) << r.bytes.size();
}

TEST(WsImageStallTest, StopDuringTheImageEndsAtAFrameBoundary) {
  std::unique_ptr<Server> server = start_small_buffers();
  ASSERT_TRUE(server);
  const test::TestModel& m = BigModel::get().m;
  StalledClient c(server->port(), "/v1/stream/big");
  ASSERT_TRUE(test::eventually([&] { return server->metrics().bytes_in_flight.load() > 0; }, 2));
  c.send(R"({"type":"stop"})");
  StreamResult r;
  ASSERT_TRUE(c.read_to_end(r));
  EXPECT_EQ(r.end["reason"], "stopped");
  EXPECT_LT(r.bytes.size(), m.bytes.size());
  EXPECT_EQ(r.end["bytes_sent"], r.bytes.size());
  expect_chunk_prefix(m, r);
  EXPECT_EQ(image_streams(*server), 0u);  // not sent whole
  EXPECT_GT(server->metrics().sendfile_bytes_total.load(), m.bytes.size());  // the image began
}

TEST(WsImageStallTest, PauseAndResumeDuringTheImageGiveTheWholeStream) {
  std::unique_ptr<Server> server = start_small_buffers();
  ASSERT_TRUE(server);
  const test::TestModel& m = BigModel::get().m;
  StalledClient c(server->port(), "/v1/stream/big");
  ASSERT_TRUE(test::eventually([&] { return server->metrics().bytes_in_flight.load() > 0; }, 2));
  c.send(R"({"type":"pause"})");
  c.ws.ping({});  // Beast answers it; the pong must not land inside a frame
  c.send(R"({"type":"resume"})");
  StreamResult r;
  ASSERT_TRUE(c.read_to_end(r));  // a pong inside a frame would fail this read
  EXPECT_EQ(r.end["reason"], "complete");
  EXPECT_EQ(r.bytes, m.bytes);
  EXPECT_EQ(c.pongs, 1);
}

TEST(WsImageStallTest, APingDuringTheImageIsAnsweredBetweenFrames) {
  std::unique_ptr<Server> server = start_small_buffers();
  ASSERT_TRUE(server);
  const test::TestModel& m = BigModel::get().m;
  StalledClient c(server->port(), "/v1/stream/big");
  ASSERT_TRUE(test::eventually([&] { return server->metrics().bytes_in_flight.load() > 0; }, 2));
  c.ws.ping({});
  StreamResult r;
  ASSERT_TRUE(c.read_to_end(r));
  EXPECT_EQ(r.bytes, m.bytes);
  EXPECT_EQ(r.end["reason"], "complete");
  EXPECT_EQ(c.pongs, 1);
}

TEST(WsImageTest, SendfileOffBuildsNoImage) {
  std::unique_ptr<Server> server = start_with(4096, SendfileMode::kOff);
  ASSERT_TRUE(server);
  test::expect_whole_model(test::stream(server->port(), "/v1/stream/bunny"), ServerModels::get()["bunny"], "bunny");
  EXPECT_EQ(image_streams(*server), 0u);
  EXPECT_EQ(server->metrics().sendfile_bytes_total.load(), 0u);
}

}  // namespace
}  // namespace pm
