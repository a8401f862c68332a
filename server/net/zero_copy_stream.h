// The plain-TCP next layer of the WebSocket and HTTP sessions: it writes slices of the shared
// model with sendfile(2) from the model's file (model_bytes.h) instead of copying them into the
// socket. Beast hands each binary frame (or the .pm route's response) down as its header and a
// slice of Model::bytes (server frames are not masked, so the payload on the wire is the
// model's bytes as they are); the header goes out with sendmsg(MSG_MORE) and the slice as page
// references. Over loopback the
// reader then copies from pages that every session shares, as with nginx's sendfile. Reads,
// text and control frames, and any buffer outside the model go through the TCP stream as
// before, and Beast still serializes all writes (one in flight, pongs and the close included).
//
// A write may also carry a tail (arm_tail): the bytes of the model's stream image
// (stream_image.h) behind its own buffers, sent with as few sendfile calls as the socket takes.
// The tail is part of that one Beast write, so no pong or ping of Beast's can fall inside it.
#pragma once

#include <sys/sendfile.h>
#include <sys/socket.h>
#include <sys/uio.h>

#include <boost/asio/compose.hpp>
#include <boost/asio/post.hpp>
#include <boost/beast/core/buffers_suffix.hpp>
#include <boost/beast/core/tcp_stream.hpp>
#include <boost/beast/websocket/teardown.hpp>
#include <atomic>
#include <cerrno>
#include <cstdint>
#include <utility>

#include "server/net/metrics.h"
#include "server/net/model_bytes.h"
#include "server/net/session_stream.h"
#include "server/net/stream_image.h"

namespace pm {

class ZeroCopyTcpStream {
 public:
  using executor_type = SessionStream::executor_type;

  // `file` (may be null or without a file: then every write goes through `next`) must outlive the
  // stream; the session holds the model that owns it, and the server's metrics, which count
  // the bytes sent by sendfile. With min_streams > 0, slices of a memfd go by sendfile only
  // while at least that many streams are open (ServerOptions::sendfile_sessions); those of a
  // spool file always do.
  ZeroCopyTcpStream(SessionStream&& next, const ModelBytes* file, Metrics& metrics,
                    int64_t min_streams)
      : next_(std::move(next)), metrics_(&metrics), min_streams_(min_streams) {
    set_file(file);
  }

  // The model whose slices the next writes send by sendfile (null: none). An HTTP session
  // sets the model of each response it writes.
  void set_file(const ModelBytes* file) {
    file_ = file != nullptr && file->has_file() ? file : nullptr;
    if (file_ != nullptr && !next_.socket().native_non_blocking()) {
      boost::beast::error_code ec;
      next_.socket().native_non_blocking(true, ec);  // sendfile must not block the thread
      if (ec) file_ = nullptr;
    }
  }

  executor_type get_executor() noexcept { return next_.get_executor(); }

  // The write whose buffers include `carrier` (the session's hello, as Beast hands it down in
  // its frame) sends, after its own buffers, image bytes from `begin` on, and completes with
  // only its own bytes counted; other writes (a pong Beast had in progress) go as they are. The
  // tail stops early at the end of the frame in progress once the socket was full (a slow
  // reader: the session goes on frame by frame, where Beast's pings may go between frames) or
  // after stop_tail(). False if the socket cannot be made non-blocking (then nothing is armed).
  bool arm_tail(const StreamImage* image, const void* carrier, uint64_t begin = 0) {
    if (!next_.socket().native_non_blocking()) {  // the setter always costs an ioctl
      boost::beast::error_code ec;
      next_.socket().native_non_blocking(true, ec);
      if (ec) return false;
    }
    tail_image_ = image;
    tail_carrier_ = carrier;
    tail_begin_ = tail_pos_ = begin;
    tail_stop_ = false;
    tail_sendfile_ = use_sendfile(&image->bytes);
    return true;
  }
  // Whether the armed tail goes by sendfile (else by send from the image's mapping).
  bool tail_by_sendfile() const { return tail_sendfile_; }
  // The session's plan changed (a control message, a close): end the tail at a frame boundary.
  void stop_tail() { tail_stop_ = true; }
  // Disarms the tail and returns how far into the image it got.
  uint64_t take_tail() {
    tail_image_ = nullptr;
    return tail_pos_;
  }
  SessionStream& next_layer() noexcept { return next_; }
  const SessionStream& next_layer() const noexcept { return next_; }

  template <class MutableBufferSequence, class ReadHandler>
  BOOST_BEAST_ASYNC_RESULT2(ReadHandler)
  async_read_some(const MutableBufferSequence& buffers, ReadHandler&& handler) {
    return next_.async_read_some(buffers, std::forward<ReadHandler>(handler));
  }

  template <class ConstBufferSequence, class WriteHandler>
  BOOST_BEAST_ASYNC_RESULT2(WriteHandler)
  async_write_some(const ConstBufferSequence& buffers, WriteHandler&& handler) {
    if (tail_image_ != nullptr && carries_tail(buffers)) {
      return boost::asio::async_compose<WriteHandler, void(boost::beast::error_code, std::size_t)>(
          TailWriteOp<ConstBufferSequence>(*this, buffers), handler, next_.socket());
    }
    if (!touches_file(buffers)) {
      return next_.async_write_some(buffers, std::forward<WriteHandler>(handler));
    }
    return boost::asio::async_compose<WriteHandler, void(boost::beast::error_code, std::size_t)>(
        WriteOp<ConstBufferSequence>(*this, buffers), handler, next_.socket());
  }

 private:
  static constexpr int kMaxIov = 16;  // Beast hands down a frame header and a payload or two

  template <class Buffers>
  bool carries_tail(const Buffers& buffers) const {
    for (auto it = boost::asio::buffer_sequence_begin(buffers);
         it != boost::asio::buffer_sequence_end(buffers); ++it) {
      if (boost::asio::const_buffer(*it).data() == tail_carrier_) return true;
    }
    return false;
  }

  // --sendfile on; or auto, and a spool file or enough streams open for a memfd's pages
  // (ServerOptions::sendfile_sessions).
  bool use_sendfile(const ModelBytes* file) const {
    return file != nullptr && file->has_file() &&
           (min_streams_ == 0 || file->spooled() ||
            metrics_->sessions_active.load(std::memory_order_relaxed) >= min_streams_);
  }

  template <class Buffers>
  bool touches_file(const Buffers& buffers) const {
    if (!use_sendfile(file_)) return false;
    for (auto it = boost::asio::buffer_sequence_begin(buffers);
         it != boost::asio::buffer_sequence_end(buffers); ++it) {
      const boost::asio::const_buffer b = *it;
      if (b.size() > 0 && file_->file_contains(b.data(), b.size())) return true;
    }
    return false;
  }

  // Writes what the socket takes now without blocking: slices of the model with sendfile(),
  // each run of other buffers with one sendmsg() (MSG_MORE while more follows), and then, if
  // given, `tail` in the same sendmsg as the run before it. Returns the bytes written, up to the
  // first short write; ec is would_block only when nothing could be written.
  template <class Buffers>
  std::size_t send_now(const Buffers& buffers, boost::beast::error_code& ec,
                       bool more_after = false, boost::asio::const_buffer tail = {}) {
    ec = {};
    const int s = next_.socket().native_handle();
    std::size_t total = 0;
    const auto end = boost::asio::buffer_sequence_end(buffers);
    auto it = boost::asio::buffer_sequence_begin(buffers);
    auto in_file = [&](const boost::asio::const_buffer& b) {
      return file_ != nullptr && file_->file_contains(b.data(), b.size());
    };
    for (;;) {
      while (it != end && boost::asio::const_buffer(*it).size() == 0) ++it;
      if (it == end && tail.size() == 0) return total;
      ssize_t n;
      std::size_t wanted;
      if (it != end && in_file(*it)) {
        const boost::asio::const_buffer b = *it;
        off_t offset = off_t(file_->offset_of(b.data()));
        wanted = b.size();
        n = ::sendfile(s, file_->fd(), &offset, b.size());
        if (n > 0) metrics_->sendfile_bytes_total.fetch_add(uint64_t(n), std::memory_order_relaxed);
        if (n > 0 && std::size_t(n) == wanted) ++it;
      } else {
        // A run of memory buffers up to the next slice of the model (or the end), in one call.
        iovec iov[kMaxIov];
        int count = 0;
        wanted = 0;
        auto run_end = it;
        for (; run_end != end && count < kMaxIov; ++run_end) {
          const boost::asio::const_buffer b = *run_end;
          if (b.size() == 0) continue;
          if (in_file(b)) break;
          iov[count++] = iovec{const_cast<void*>(b.data()), b.size()};
          wanted += b.size();
        }
        const bool with_tail = run_end == end && tail.size() > 0 && count < kMaxIov;
        if (with_tail) {
          iov[count++] = iovec{const_cast<void*>(tail.data()), tail.size()};
          wanted += tail.size();
        }
        const bool more = more_after || (run_end != end) || (tail.size() > 0 && !with_tail);
        msghdr msg{};
        msg.msg_iov = iov;
        msg.msg_iovlen = std::size_t(count);
        n = ::sendmsg(s, &msg, MSG_NOSIGNAL | MSG_DONTWAIT | (more ? MSG_MORE : 0));
        if (n > 0 && std::size_t(n) == wanted) {
          it = run_end;
          if (with_tail) tail = {};
        }
      }
      if (n < 0) {
        if (errno == EINTR) continue;
        if (total == 0) {
          ec = (errno == EAGAIN || errno == EWOULDBLOCK)
                   ? boost::beast::error_code(boost::asio::error::would_block)
                   : boost::beast::error_code(errno, boost::system::system_category());
        }
        return total;  // an error after some bytes shows again on the next call
      }
      if (n == 0) {  // sendfile at the end of the file: the copy is shorter than the slice
        if (total == 0) ec = boost::asio::error::eof;
        return total;
      }
      total += std::size_t(n);
      if (std::size_t(n) < wanted) return total;
    }
  }

  // One async_write_some: try at once; if the socket is full, wait until it is writable.
  template <class Buffers>
  struct WriteOp {
    WriteOp(ZeroCopyTcpStream& s, const Buffers& b) : stream(s), buffers(b) {}

    ZeroCopyTcpStream& stream;
    Buffers buffers;
    enum class State { kStart, kPosted, kWaiting } state = State::kStart;
    boost::beast::error_code result;
    std::size_t bytes = 0;

    template <class Self>
    void operator()(Self& self, boost::beast::error_code ec = {}) {
      if (state == State::kPosted) return self.complete(result, bytes);
      if (state == State::kWaiting && ec) return self.complete(ec, 0);
      bytes = stream.send_now(buffers, result);
      if (result == boost::asio::error::would_block) {
        state = State::kWaiting;
        return stream.next_.socket().async_wait(boost::asio::socket_base::wait_write,
                                                std::move(self));
      }
      // After a wait this is a continuation and may complete; the initiating call may not.
      if (state == State::kWaiting) return self.complete(result, bytes);
      state = State::kPosted;
      boost::asio::post(std::move(self));
    }
  };

  // The unsent rest of an image tail that is sent from the image's mapping.
  boost::asio::const_buffer memory_tail() const {
    return {tail_image_->bytes.data() + tail_pos_, tail_image_->size() - tail_pos_};
  }

  // Sends tail bytes up to the image's end (after tail_stop_, the end of the frame in progress).
  // True when nothing is left; else ec says why (would_block: the socket is full).
  bool send_tail(boost::beast::error_code& ec) {
    ec = {};
    const int s = next_.socket().native_handle();
    for (;;) {
      if (tail_stop_ && tail_pos_ == tail_begin_) return true;  // nothing of it started
      const uint64_t limit = tail_stop_ ? tail_image_->boundary_after(tail_pos_) : tail_image_->size();
      if (tail_pos_ >= limit) return true;
      ssize_t n;
      if (tail_sendfile_) {
        off_t offset = off_t(tail_pos_);
        n = ::sendfile(s, tail_image_->bytes.fd(), &offset, limit - tail_pos_);
      } else {
        n = ::send(s, tail_image_->bytes.data() + tail_pos_, limit - tail_pos_,
                   MSG_NOSIGNAL | MSG_DONTWAIT);
      }
      if (n > 0) {
        tail_pos_ += uint64_t(n);
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
        ec = boost::asio::error::would_block;
      } else {
        ec = n == 0 ? boost::beast::error_code(boost::asio::error::eof)
                    : boost::beast::error_code(errno, boost::system::system_category());
      }
      return false;
    }
  }

  // One async_write_some with a tail: the write's own buffers, then the tail; completes with
  // the size of its own buffers (Beast's frame) once the tail is done or stopped.
  template <class Buffers>
  struct TailWriteOp {
    TailWriteOp(ZeroCopyTcpStream& s, const Buffers& b)
        : stream(s), head(b), head_size(boost::asio::buffer_size(b)) {}

    ZeroCopyTcpStream& stream;
    boost::beast::buffers_suffix<Buffers> head;  // the write's own bytes not yet sent
    std::size_t head_size;
    bool waited = false;  // completion from a wait may be direct; from the initiation, posted
    bool posted = false;
    boost::beast::error_code result;

    template <class Self>
    void operator()(Self& self, boost::beast::error_code ec = {}) {
      if (posted) return self.complete(result, result ? 0 : head_size);
      if (ec) return finish(self, ec);
      for (;;) {
        if (const std::size_t head_left = boost::asio::buffer_size(head); head_left > 0) {
          // A tail from memory goes in the head's own sendmsg; one by sendfile follows it.
          const boost::asio::const_buffer tail = stream.tail_sendfile_ || stream.tail_stop_
                                                     ? boost::asio::const_buffer{}
                                                     : stream.memory_tail();
          const std::size_t n = stream.send_now(head, ec, /*more_after=*/tail.size() == 0, tail);
          head.consume(std::min(n, head_left));
          stream.tail_pos_ += n - std::min(n, head_left);
          if (!ec) continue;
        } else if (stream.send_tail(ec)) {
          return finish(self, {});
        } else if (ec == boost::asio::error::would_block && !stream.tail_stop_) {
          // A full socket: finish the frame in progress, then frame by frame. Until then
          // its rest is in flight, as a frame write's would be.
          stream.tail_stop_ = true;
          stream.tail_in_flight_ = stream.tail_image_->boundary_after(stream.tail_pos_) - stream.tail_pos_;
          stream.metrics_->bytes_in_flight.fetch_add(int64_t(stream.tail_in_flight_),
                                                     std::memory_order_relaxed);
        }
        if (ec != boost::asio::error::would_block) return finish(self, ec);
        waited = true;
        return stream.next_.socket().async_wait(boost::asio::socket_base::wait_write,
                                                std::move(self));
      }
    }

    template <class Self>
    void finish(Self& self, boost::beast::error_code ec) {
      stream.tail_image_ = nullptr;  // one write carries it; take_tail() tells how far it got
      stream.metrics_->bytes_in_flight.fetch_sub(int64_t(std::exchange(stream.tail_in_flight_, 0)),
                                                 std::memory_order_relaxed);
      if (waited) return self.complete(ec, ec ? 0 : head_size);
      result = ec;
      posted = true;
      boost::asio::post(std::move(self));
    }
  };

  SessionStream next_;
  const ModelBytes* file_ = nullptr;
  Metrics* metrics_;
  int64_t min_streams_;
  const StreamImage* tail_image_ = nullptr;  // armed: the carrier's write carries the tail
  const void* tail_carrier_ = nullptr;
  uint64_t tail_begin_ = 0;
  uint64_t tail_pos_ = 0;  // image offset sent so far
  bool tail_stop_ = false;
  bool tail_sendfile_ = false;
  uint64_t tail_in_flight_ = 0;  // counted in Metrics::bytes_in_flight while the tail waits
};

// Beast's WebSocket close ends with a TCP teardown of the next layer; the TCP stream's does it.
inline void teardown(boost::beast::role_type role, ZeroCopyTcpStream& stream,
                     boost::beast::error_code& ec) {
  using boost::beast::websocket::teardown;
  teardown(role, stream.next_layer(), ec);
}

template <class TeardownHandler>
void async_teardown(boost::beast::role_type role, ZeroCopyTcpStream& stream,
                    TeardownHandler&& handler) {
  using boost::beast::websocket::async_teardown;
  async_teardown(role, stream.next_layer(), std::forward<TeardownHandler>(handler));
}

}  // namespace pm
