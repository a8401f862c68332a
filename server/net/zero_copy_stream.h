// The plain-TCP next layer of the WebSocket sessions: it writes slices of the shared model with
// sendfile(2) from the model's sealed memfd (model_bytes.h) instead of copying them into the
// socket. Beast hands each binary frame down as its header and a slice of Model::bytes (server
// frames are not masked, so the payload on the wire is the model's bytes as they are); the
// header goes out with send(MSG_MORE) and the slice as page references. Over loopback the
// reader then copies from pages that every session shares, as with nginx's sendfile. Reads,
// text and control frames, and any buffer outside the model go through the tcp_stream as
// before, and Beast still serializes all writes (one in flight, pongs and the close included).
#pragma once

#include <sys/sendfile.h>
#include <sys/socket.h>

#include <boost/asio/compose.hpp>
#include <boost/asio/post.hpp>
#include <boost/beast/core/tcp_stream.hpp>
#include <boost/beast/websocket/teardown.hpp>
#include <atomic>
#include <cerrno>
#include <cstdint>
#include <utility>

#include "server/net/metrics.h"
#include "server/net/model_bytes.h"

namespace pm {

class ZeroCopyTcpStream {
 public:
  using executor_type = boost::beast::tcp_stream::executor_type;

  // `file` (may be null or without a memfd: then every write goes through `next`) must outlive the
  // stream; the session holds the model that owns it, and the server's metrics, which count
  // the bytes sent by sendfile. With min_streams > 0, slices go by sendfile only while at least
  // that many streams are open (ServerOptions::sendfile_sessions).
  ZeroCopyTcpStream(boost::beast::tcp_stream&& next, const ModelBytes* file, Metrics& metrics,
                    int64_t min_streams)
      : next_(std::move(next)),
        file_(file != nullptr && file->has_file() ? file : nullptr),
        metrics_(&metrics),
        min_streams_(min_streams) {
    if (file_ != nullptr) {
      boost::beast::error_code ec;
      next_.socket().native_non_blocking(true, ec);  // sendfile must not block the thread
      if (ec) file_ = nullptr;
    }
  }

  executor_type get_executor() noexcept { return next_.get_executor(); }
  boost::beast::tcp_stream& next_layer() noexcept { return next_; }
  const boost::beast::tcp_stream& next_layer() const noexcept { return next_; }

  template <class MutableBufferSequence, class ReadHandler>
  BOOST_BEAST_ASYNC_RESULT2(ReadHandler)
  async_read_some(const MutableBufferSequence& buffers, ReadHandler&& handler) {
    return next_.async_read_some(buffers, std::forward<ReadHandler>(handler));
  }

  template <class ConstBufferSequence, class WriteHandler>
  BOOST_BEAST_ASYNC_RESULT2(WriteHandler)
  async_write_some(const ConstBufferSequence& buffers, WriteHandler&& handler) {
    if (!touches_file(buffers)) {
      return next_.async_write_some(buffers, std::forward<WriteHandler>(handler));
    }
    return boost::asio::async_compose<WriteHandler, void(boost::beast::error_code, std::size_t)>(
        WriteOp<ConstBufferSequence>(*this, buffers), handler, next_.socket());
  }

 private:
  template <class Buffers>
  bool touches_file(const Buffers& buffers) const {
    if (file_ == nullptr) return false;
    if (min_streams_ > 0 &&
        metrics_->sessions_active.load(std::memory_order_relaxed) < min_streams_) {
      return false;
    }
    for (auto it = boost::asio::buffer_sequence_begin(buffers);
         it != boost::asio::buffer_sequence_end(buffers); ++it) {
      const boost::asio::const_buffer b = *it;
      if (b.size() > 0 && file_->file_contains(b.data(), b.size())) return true;
    }
    return false;
  }

  // Writes what the socket takes now without blocking: slices of the model with sendfile(),
  // other buffers with send() (MSG_MORE while more follows). Returns the bytes written, up to
  // the first short write; ec is would_block only when nothing could be written.
  template <class Buffers>
  std::size_t send_now(const Buffers& buffers, boost::beast::error_code& ec) {
    ec = {};
    const int s = next_.socket().native_handle();
    std::size_t total = 0;
    const auto end = boost::asio::buffer_sequence_end(buffers);
    for (auto it = boost::asio::buffer_sequence_begin(buffers); it != end;) {
      const boost::asio::const_buffer b = *it;
      if (b.size() == 0) {
        ++it;
        continue;
      }
      ssize_t n;
      if (file_->file_contains(b.data(), b.size())) {
        off_t offset = off_t(file_->offset_of(b.data()));
        n = ::sendfile(s, file_->fd(), &offset, b.size());
        if (n > 0) metrics_->sendfile_bytes_total.fetch_add(uint64_t(n), std::memory_order_relaxed);
      } else {
        const bool more = std::next(it) != end;
        n = ::send(s, b.data(), b.size(), MSG_NOSIGNAL | MSG_DONTWAIT | (more ? MSG_MORE : 0));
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
      if (std::size_t(n) < b.size()) return total;
      ++it;
    }
    return total;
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

  boost::beast::tcp_stream next_;
  const ModelBytes* file_;
  Metrics* metrics_;
  int64_t min_streams_;
};

// Beast's WebSocket close ends with a TCP teardown of the next layer; the tcp_stream's does it.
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
