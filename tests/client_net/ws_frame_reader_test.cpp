#include "client/net/ws_frame_reader.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <string>
#include <vector>

namespace pm::net {
namespace {

using Opcode = WsFrameReader::Opcode;
using Bytes = std::vector<uint8_t>;

// One unmasked server frame; `length_form` 0 picks the minimal length encoding, 126 or 127 forces
// the 16- or 64-bit one.
Bytes frame(bool fin, uint8_t opcode, const std::string& payload, int length_form = 0) {
  Bytes out;
  out.push_back(uint8_t((fin ? 0x80 : 0) | opcode));
  const uint64_t n = payload.size();
  if (length_form == 0) length_form = n < 126 ? 0 : n <= 0xffff ? 126 : 127;
  if (length_form == 126) {
    out.push_back(126);
    out.push_back(uint8_t(n >> 8));
    out.push_back(uint8_t(n));
  } else if (length_form == 127) {
    out.push_back(127);
    for (int shift = 56; shift >= 0; shift -= 8) out.push_back(uint8_t(n >> shift));
  } else {
    out.push_back(uint8_t(n));
  }
  out.insert(out.end(), payload.begin(), payload.end());
  return out;
}

Bytes concat(const std::vector<Bytes>& parts) {
  Bytes out;
  for (const Bytes& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

std::string pattern(size_t n) {
  std::string s(n, '\0');
  for (size_t i = 0; i < n; ++i) s[i] = char((i * 31 + i / 251) & 0xff);
  return s;
}

// A log line: kind ('D' data message, 'C' control frame), opcode, payload. Built with append:
// GCC 12 warns falsely (-Wrestrict) on "literal" + std::string chains.
std::string entry(char kind, Opcode op, const std::string& payload) {
  std::string s(1, kind);
  s.append(std::to_string(int(op))).append(":").append(payload);
  return s;
}

// Records whole messages ("D<opcode>:" + payload) and control frames ("C<opcode>:" + payload)
// in order, so a stream fed in any slicing must give the same log.
class Recorder : public WsFrameReader::Handler {
 public:
  bool on_data(Opcode opcode, const uint8_t* data, size_t size, bool message_done) override {
    ++calls;
    EXPECT_TRUE(opcode == Opcode::kText || opcode == Opcode::kBinary);
    if (!open_) open_opcode_ = opcode;
    EXPECT_EQ(opcode, open_opcode_) << "a message's slices must carry its opcode";
    EXPECT_TRUE(size > 0 || message_done) << "an empty slice that ends nothing";
    open_ = true;
    current_.append(reinterpret_cast<const char*>(data), size);
    if (message_done) {
      log.push_back(entry('D', opcode, current_));
      current_.clear();
      open_ = false;
    }
    return --stop_in != 0;
  }
  bool on_control(Opcode opcode, const uint8_t* payload, size_t size) override {
    ++calls;
    log.push_back(entry('C', opcode, std::string(reinterpret_cast<const char*>(payload), size)));
    return --stop_in != 0;
  }

  std::vector<std::string> log;
  int calls = 0;
  int stop_in = -1;  // return false on this call (counting down); -1: never

 private:
  bool open_ = false;
  Opcode open_opcode_ = Opcode::kBinary;
  std::string current_;
};

// Feeds `bytes` in the given slice sizes (cycled), expecting every byte to be consumed.
std::vector<std::string> feed_sliced(const Bytes& bytes, const std::vector<size_t>& slices) {
  WsFrameReader reader;
  Recorder rec;
  size_t at = 0;
  for (size_t k = 0; at < bytes.size(); ++k) {
    const size_t n = std::min(slices[k % slices.size()], bytes.size() - at);
    Result<size_t> r = reader.feed(bytes.data() + at, n, rec);
    EXPECT_TRUE(r) << r.status().message();
    if (!r) break;
    EXPECT_EQ(*r, n);
    at += n;
  }
  EXPECT_TRUE(reader.at_message_boundary());
  return rec.log;
}

std::vector<std::string> feed_whole(const Bytes& bytes) { return feed_sliced(bytes, {bytes.size()}); }

std::string data_entry(Opcode op, const std::string& payload) { return entry('D', op, payload); }

TEST(WsFrameReaderTest, OneBinaryFrameWith7BitLength) {
  const std::string payload("hello\x00\xff world", 13);
  EXPECT_EQ(feed_whole(frame(true, 2, payload)), std::vector<std::string>{data_entry(Opcode::kBinary, payload)});
}

TEST(WsFrameReaderTest, SixteenBitLength) {
  const std::string payload = pattern(300);
  const Bytes f = frame(true, 2, payload);
  ASSERT_EQ(f[1], 126);
  EXPECT_EQ(feed_whole(f), std::vector<std::string>{data_entry(Opcode::kBinary, payload)});
}

TEST(WsFrameReaderTest, SixtyFourBitLengthReassembledByteExact) {
  const std::string payload = pattern(70000);
  const Bytes f = frame(true, 2, payload);
  ASSERT_EQ(f[1], 127);
  EXPECT_EQ(feed_whole(f), std::vector<std::string>{data_entry(Opcode::kBinary, payload)});
  EXPECT_EQ(feed_sliced(f, {4096, 1, 7}), std::vector<std::string>{data_entry(Opcode::kBinary, payload)});
}

TEST(WsFrameReaderTest, AcceptsNonMinimalLengths) {
  const Bytes stream = concat({frame(true, 1, "abc", 126), frame(true, 2, "de", 127)});
  EXPECT_EQ(feed_whole(stream),
            (std::vector<std::string>{data_entry(Opcode::kText, "abc"), data_entry(Opcode::kBinary, "de")}));
}

TEST(WsFrameReaderTest, ZeroLengthFinalFrameGivesOneEmptyCall) {
  WsFrameReader reader;
  Recorder rec;
  const Bytes stream = concat({frame(false, 1, "ab"), frame(true, 0, "")});
  Result<size_t> r = reader.feed(stream.data(), stream.size(), rec);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(rec.calls, 2);
  EXPECT_EQ(rec.log, std::vector<std::string>{data_entry(Opcode::kText, "ab")});
  EXPECT_TRUE(reader.at_message_boundary());
}

TEST(WsFrameReaderTest, ManyFramesInOneBuffer) {
  std::vector<Bytes> frames;
  std::vector<std::string> expected;
  for (int k = 0; k < 50; ++k) {
    const std::string payload = pattern(size_t(k * 7)) + std::to_string(k);
    frames.push_back(frame(true, k % 2 ? 1 : 2, payload));
    expected.push_back(data_entry(k % 2 ? Opcode::kText : Opcode::kBinary, payload));
  }
  EXPECT_EQ(feed_whole(concat(frames)), expected);
}

TEST(WsFrameReaderTest, EverySplitPointGivesTheSameCallbacks) {
  const std::string close_payload = std::string("\x03\xe8", 2) + "normal closure";
  const Bytes stream = concat({
      frame(true, 1, "{\"type\":\"hello\"}"),
      frame(true, 2, pattern(300)),
      frame(true, 9, "ping-1"),
      frame(false, 2, pattern(200)),
      frame(true, 9, "ping-2"),
      frame(false, 0, pattern(130)),
      frame(true, 0, "tail"),
      frame(true, 10, ""),
      frame(true, 8, close_payload),
  });
  const std::vector<std::string> expected = {
      data_entry(Opcode::kText, "{\"type\":\"hello\"}"),
      data_entry(Opcode::kBinary, pattern(300)),
      entry('C', Opcode::kPing, "ping-1"),
      entry('C', Opcode::kPing, "ping-2"),
      data_entry(Opcode::kBinary, pattern(200) + pattern(130) + "tail"),
      entry('C', Opcode::kPong, ""),
      entry('C', Opcode::kClose, close_payload),
  };
  ASSERT_EQ(feed_whole(stream), expected);
  EXPECT_EQ(feed_sliced(stream, {1}), expected);
  for (size_t cut = 1; cut < stream.size(); ++cut) {
    ASSERT_EQ(feed_sliced(stream, {cut, stream.size()}), expected) << "cut at " << cut;
  }
  std::mt19937 rng(6455);
  for (int round = 0; round < 200; ++round) {
    std::vector<size_t> slices;
    for (int k = 0; k < 64; ++k) slices.push_back(std::uniform_int_distribution<size_t>(1, 40)(rng));
    ASSERT_EQ(feed_sliced(stream, slices), expected) << "round " << round;
  }
}

TEST(WsFrameReaderTest, HandlerReturningFalseStopsAndTheRestContinues) {
  const Bytes stream = concat({frame(true, 1, "one"), frame(true, 9, "p"), frame(true, 2, "three")});
  const std::vector<std::string> expected = {data_entry(Opcode::kText, "one"), "C9:p",
                                             data_entry(Opcode::kBinary, "three")};
  const size_t first = frame(true, 1, "one").size();
  const size_t second = first + frame(true, 9, "p").size();
  WsFrameReader reader;
  Recorder rec;
  rec.stop_in = 1;  // stop on the first call
  Result<size_t> r = reader.feed(stream.data(), stream.size(), rec);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(*r, first);
  EXPECT_TRUE(reader.at_message_boundary());
  rec.stop_in = 1;  // then on the ping
  r = reader.feed(stream.data() + first, stream.size() - first, rec);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(*r, second - first);
  rec.stop_in = -1;
  r = reader.feed(stream.data() + second, stream.size() - second, rec);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(*r, stream.size() - second);
  EXPECT_EQ(rec.log, expected);
}

TEST(WsFrameReaderTest, StopAtTheEndOfASplitFrameLeavesTheNextFrame) {
  const Bytes f = frame(true, 2, pattern(100));
  const Bytes stream = concat({f, frame(true, 1, "next")});
  WsFrameReader reader;
  Recorder rec;
  Result<size_t> r = reader.feed(stream.data(), 50, rec);  // header + 48 payload bytes
  ASSERT_TRUE(r);
  EXPECT_EQ(*r, 50u);
  rec.stop_in = 1;  // stop on the slice that ends the first message
  r = reader.feed(stream.data() + 50, stream.size() - 50, rec);
  ASSERT_TRUE(r);
  EXPECT_EQ(*r, f.size() - 50);
  EXPECT_TRUE(reader.at_message_boundary());
  r = reader.feed(stream.data() + f.size(), stream.size() - f.size(), rec);
  ASSERT_TRUE(r);
  EXPECT_EQ(*r, stream.size() - f.size());
  EXPECT_EQ(rec.log, (std::vector<std::string>{data_entry(Opcode::kBinary, pattern(100)),
                                               data_entry(Opcode::kText, "next")}));
}

TEST(WsFrameReaderTest, RejectsBadFramesNamingTheProblem) {
  Bytes masked = frame(true, 2, "abcd");
  masked[1] |= 0x80;
  Bytes rsv = frame(true, 2, "abcd");
  rsv[0] |= 0x40;
  Bytes top_bit = frame(true, 2, "", 127);
  top_bit[2] = 0x80;
  Bytes long_ping = {0x89, 126, 0x00, 0x7e};
  const std::pair<Bytes, const char*> cases[] = {
      {masked, "masked frame from the server"},
      {rsv, "RSV bits"},
      {frame(true, 3, "x"), "unknown opcode 3"},
      {frame(false, 9, "x"), "fragmented control frame"},
      {long_ping, "longer than 125 bytes"},
      {frame(true, 0, "x"), "continuation frame outside a fragmented message"},
      {concat({frame(false, 2, "x"), frame(true, 1, "y")}), "while a fragmented message is open"},
      {top_bit, "top bit set"},
  };
  for (const auto& [bytes, what] : cases) {
    WsFrameReader reader;
    Recorder rec;
    Result<size_t> r = reader.feed(bytes.data(), bytes.size(), rec);
    ASSERT_FALSE(r) << what;
    EXPECT_EQ(r.status().code(), StatusCode::kParseError);
    EXPECT_NE(r.status().message().find(what), std::string::npos) << what << ": " << r.status().message();
    EXPECT_NE(r.status().message().find("WebSocket: "), std::string::npos) << r.status().message();
  }
}

TEST(WsFrameReaderTest, ErrorIsSticky) {
  WsFrameReader reader;
  Recorder rec;
  const Bytes bad = frame(true, 3, "x");
  Result<size_t> r = reader.feed(bad.data(), bad.size(), rec);
  ASSERT_FALSE(r);
  const std::string message = r.status().message();
  const Bytes good = frame(true, 2, "fine");
  r = reader.feed(good.data(), good.size(), rec);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.status().message(), message);
  r = reader.feed(good.data(), 0, rec);  // even an empty slice
  ASSERT_FALSE(r);
  EXPECT_EQ(r.status().message(), message);
  EXPECT_EQ(rec.calls, 0);
}

TEST(WsFrameReaderTest, AtMessageBoundary) {
  WsFrameReader reader;
  Recorder rec;
  EXPECT_TRUE(reader.at_message_boundary());
  const Bytes f = frame(true, 2, pattern(300));  // 4-byte header
  ASSERT_TRUE(reader.feed(f.data(), 1, rec));
  EXPECT_FALSE(reader.at_message_boundary()) << "mid-header (1 byte)";
  ASSERT_TRUE(reader.feed(f.data() + 1, 2, rec));
  EXPECT_FALSE(reader.at_message_boundary()) << "mid-header (3 bytes)";
  ASSERT_TRUE(reader.feed(f.data() + 3, 100, rec));
  EXPECT_FALSE(reader.at_message_boundary()) << "mid-payload";
  ASSERT_TRUE(reader.feed(f.data() + 103, f.size() - 103, rec));
  EXPECT_TRUE(reader.at_message_boundary()) << "after a complete message";

  const Bytes first = frame(false, 1, "part");
  ASSERT_TRUE(reader.feed(first.data(), first.size(), rec));
  EXPECT_FALSE(reader.at_message_boundary()) << "mid-fragmented-message";
  const Bytes ping = frame(true, 9, "p");
  ASSERT_TRUE(reader.feed(ping.data(), ping.size(), rec));
  EXPECT_FALSE(reader.at_message_boundary()) << "a ping does not end the message";
  const Bytes last = frame(true, 0, "s");
  ASSERT_TRUE(reader.feed(last.data(), last.size(), rec));
  EXPECT_TRUE(reader.at_message_boundary());
  EXPECT_EQ(rec.log, (std::vector<std::string>{data_entry(Opcode::kBinary, pattern(300)), "C9:p",
                                               data_entry(Opcode::kText, "parts")}));
}

TEST(WsFrameReaderTest, ResetClearsErrorAndPartialState) {
  WsFrameReader reader;
  Recorder rec;
  const Bytes bad = frame(true, 3, "x");
  ASSERT_FALSE(reader.feed(bad.data(), bad.size(), rec));
  reader.reset();
  EXPECT_TRUE(reader.at_message_boundary());
  const Bytes good = frame(true, 1, "ok");
  Result<size_t> r = reader.feed(good.data(), good.size(), rec);
  ASSERT_TRUE(r) << r.status().message();

  // A partial header, a partial payload and an open fragmented message are all forgotten.
  const Bytes open = concat({frame(false, 2, "xx"), frame(true, 0, pattern(300))});
  ASSERT_TRUE(reader.feed(open.data(), 6, rec));
  EXPECT_FALSE(reader.at_message_boundary());
  EXPECT_EQ(rec.log, std::vector<std::string>{data_entry(Opcode::kText, "ok")});
  reader.reset();
  EXPECT_TRUE(reader.at_message_boundary());
  Recorder fresh;  // the handler's half-message is the caller's to drop
  const Bytes text = frame(true, 1, "fresh");  // would be an error inside the open message
  r = reader.feed(text.data(), text.size(), fresh);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(fresh.log, std::vector<std::string>{data_entry(Opcode::kText, "fresh")});
}

}  // namespace
}  // namespace pm::net
