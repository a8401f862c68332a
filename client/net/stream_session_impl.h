// The streaming session as a template over its transport (kTls: TLS or plain TCP).
// Included only by stream_session_tcp.cpp and stream_session_tls.cpp, one instantiation
// each, so that the two heavy Beast instantiations compile in parallel.
#pragma once

#include "client/net/stream_session.h"

#include <openssl/ssl.h>
#include <sys/socket.h>

#include <algorithm>
#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <random>
#include <type_traits>
#include <utility>
#include <variant>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>

#include <nlohmann/json.hpp>

#include "client/net/connect.h"
#include "client/net/payload_sink.h"
#include "client/net/ws_frame_reader.h"
#include "proto/pm_format.h"

namespace pm::net {
namespace session_detail {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace ssl = asio::ssl;
using tcp = asio::ip::tcp;
using Clock = std::chrono::steady_clock;

// Frames may group several chunks; each chunk is capped by the decoder anyway.
inline constexpr uint64_t kMaxMessageBytes = uint64_t(2) * kDefaultMaxChunkPayload + 4096;

// What an HTTP refusal of the upgrade means, for the message (PROTOCOL.md 6.1).
inline const char* refusal_meaning(int status) {
  switch (status) {
    case 400: return "bad query parameter";
    case 401: return "missing or wrong token (give --token)";
    case 404: return "unknown model or bad id";
    case 409: return "resume refused: the model changed on the server";
    case 416: return "resume refused: from_batch beyond the model's batches";
    case 503: return "too many sessions";
    default: return "not a pmstream stream";
  }
}

inline std::string query_for(const StreamRequest& r, std::optional<uint32_t> from_batch,
                      uint32_t checksum, uint64_t bytes_so_far, bool keep_open) {
  std::string q;
  const auto add = [&q](const char* name, const std::string& value) {
    if (!q.empty()) q += '&';
    q.append(name).append("=").append(value);
  };
  if (r.max_faces) add("max_faces", std::to_string(*r.max_faces));
  if (r.max_error) {
    char text[32];
    std::snprintf(text, sizeof(text), "%.9g", *r.max_error);
    add("max_error", text);
  }
  // The server counts max_bytes per connection: ask a resumed one only for what is left.
  if (r.max_bytes) add("max_bytes", std::to_string(*r.max_bytes - std::min(*r.max_bytes, bytes_so_far)));
  if (r.rate > 0) add("rate", std::to_string(r.rate));
  if (from_batch) {
    char hex[16];
    std::snprintf(hex, sizeof(hex), "%08x", unsigned(checksum));
    add("from_batch", std::to_string(*from_batch));
    add("checksum", hex);
  }
  if (keep_open) add("keep_open", "1");
  add("format", version_string(kPmVersionMajor, r.format_minor));
  return q;
}

template <bool kTls>
class Session : public std::enable_shared_from_this<Session<kTls>> {
  using Tcp = beast::tcp_stream;
  using Next = std::conditional_t<kTls, beast::ssl_stream<Tcp>, Tcp>;
  using Ws = websocket::stream<Next>;

 public:
  Session(asio::io_context& ioc, ssl::context* tls, const StreamRequest& request,
          const SessionOptions& options, StreamObserver* observer, StreamDone done)
      : strand_(asio::make_strand(ioc)),
        tls_(tls),
        request_(request),
        options_(options),
        observer_(observer),
        done_(std::move(done)),
        resolver_(strand_),
        timer_(strand_),
        idle_timer_(strand_),
        rng_(options.seed),
        sink_(options.decode, options.keep_vsplits) {
    if (!options_.decode) {
      discard_size_ = std::max<size_t>(options_.discard_read_bytes, 4096);
      discard_buffer_.reset(new uint8_t[discard_size_]);  // not zeroed: the kernel fills it
    }
  }

  void start() {
    t0_ = Clock::now();
    asio::dispatch(strand_, beast::bind_front_handler(&Session::do_connect, this->shared_from_this()));
  }

 private:
  double since_start() const {
    return std::chrono::duration<double>(Clock::now() - t0_).count();
  }

  // --- connecting ------------------------------------------------------------------------

  void do_connect() {
    ++result_.connections;
    ++connection_id_;
    connection_bytes_ = 0;
    write_in_flight_ = false;
    close_wanted_ = false;
    close_sent_ = false;
    hello_seen_ = false;
    end_seen_ = false;
    text_.clear();
    buffer_.clear();  // a message cut short by the lost connection must not prefix the next
    raw_reads_ = false;  // a new connection starts with Beast reads (the handshake's bytes)
    raw_frames_.reset();
    raw_pending_.clear();
    if constexpr (kTls) {
      ws_.emplace(strand_, *tls_);
    } else {
      ws_.emplace(strand_);
    }
    ws_->binary(true);
    ws_->read_message_max(kMaxMessageBytes);
    beast::get_lowest_layer(*ws_).expires_after(options_.handshake_timeout);
    async_connect_to(request_.url, resolver_, beast::get_lowest_layer(*ws_),
                     [self = this->shared_from_this()](beast::error_code ec, bool resolved) {
                       if (!resolved) {
                         return self->fail("resolve", "cannot resolve host '" + self->request_.url.host +
                                                          "': " + ec.message());
                       }
                       self->on_connect(ec);
                     });
  }

  void on_connect(beast::error_code ec) {
    if (ec) return connection_lost("connect", "cannot connect to " + request_.url.host_header + ": " + ec.message());
    // Small control messages (the stream message of keep_open) go out at once.
    beast::error_code ignored;
    beast::get_lowest_layer(*ws_).socket().set_option(tcp::no_delay(true), ignored);
    if constexpr (kTls) {
      if (!prepare_tls_client(ws_->next_layer(), request_.url.host)) {
        return fail("tls", "cannot set the TLS server name");
      }
      ws_->next_layer().async_handshake(
          ssl::stream_base::client,
          beast::bind_front_handler(&Session::on_tls_handshake, this->shared_from_this()));
    } else {
      do_ws_handshake();
    }
  }

  void on_tls_handshake(beast::error_code ec) {
    if (ec) return fail("tls", "TLS handshake with " + request_.url.host_header + " failed: " + ec.message());
    do_ws_handshake();
  }

  void do_ws_handshake() {
    // The WebSocket stream has its own timeouts; the TCP one must be off from here on.
    beast::get_lowest_layer(*ws_).expires_never();
    websocket::stream_base::timeout timeout;
    timeout.handshake_timeout = options_.response_timeout;
    // Beast re-arms its idle timer on every read (a timer cancel, a handler and a
    // timerfd_settime each): discard mode reads a slice per frame or less, so it keeps the
    // idle timeout and the keep-alive pings itself (watch_idle), at a tick per half timeout.
    timeout.idle_timeout = own_idle_watch() ? websocket::stream_base::none() : options_.idle_timeout;
    timeout.keep_alive_pings = !own_idle_watch();
    ws_->set_option(timeout);
    if (own_idle_watch()) {
      ws_->control_callback([this](websocket::frame_type, beast::string_view) { idle_activity_ = true; });
    }
    ws_->set_option(websocket::stream_base::decorator(
        [token = request_.token](websocket::request_type& req) {
          req.set(http::field::user_agent, "pmstream-client");
          if (!token.empty()) req.set(http::field::authorization, "Bearer " + token);
        }));
    std::optional<uint32_t> from_batch;
    uint32_t checksum = 0;
    uint64_t so_far = 0;
    if (resuming_) {
      from_batch = resume_batch_;
      checksum = result_.hello.finest_checksum;
      so_far = stream_bytes();
    }
    const std::string target =
        request_target(request_.url, query_for(request_, from_batch, checksum, so_far, bool(options_.again)));
    response_ = {};
    response_.result(http::status::unknown);  // stays 0 unless a response arrives
    ws_->async_handshake(response_, request_.url.host_header, target,
                         beast::bind_front_handler(&Session::on_ws_handshake, this->shared_from_this()));
  }

  void on_ws_handshake(beast::error_code ec) {
    const int status = int(response_.result_int());
    if (ec == websocket::error::upgrade_declined || (ec && status != 0 && status != 101)) {
      // Refusals are plain HTTP answers with a short reason (PROTOCOL.md 6.1).
      std::string body = response_.body().substr(0, 200);
      while (!body.empty() && (body.back() == '\n' || body.back() == '\r')) body.pop_back();
      result_.http_status = status;
      const std::string reason(response_.reason());
      return fail("http_" + std::to_string(status),
                  "server refused the stream of '" + request_.url.model + "': " +
                      std::to_string(status) + " " + reason + " (" + refusal_meaning(status) + ")" +
                      (body.empty() ? "" : ": " + body));
    }
    if (ec) return connection_lost("handshake", "WebSocket handshake failed: " + ec.message());
    if (own_idle_watch()) {
      idle_activity_ = false;
      idle_pinged_ = false;
      idle_timed_out_ = false;
      watch_idle(connection_id_);
    }
    do_read();
  }

  // --- the idle timeout of discard mode ----------------------------------------------------

  bool own_idle_watch() const { return !options_.decode; }

  // Beast's rule: after half the idle timeout without a byte (a read completed or a control
  // frame), a ping; after another half, the connection is dropped as timed out. The timer
  // holds the session weakly, so a finished session goes at once.
  void watch_idle(uint32_t connection) {
    idle_timer_.expires_after(options_.idle_timeout / 2);
    idle_timer_.async_wait([weak = this->weak_from_this(), connection](beast::error_code ec) {
      const auto self = weak.lock();
      if (ec || !self || connection != self->connection_id_ || !self->ws_ || self->finished_) return;
      self->on_idle_tick(connection);
    });
  }

  void on_idle_tick(uint32_t connection) {
    if (idle_activity_) {
      idle_activity_ = false;
      idle_pinged_ = false;
      return watch_idle(connection);
    }
    if (!idle_pinged_) {
      idle_pinged_ = true;
      ws_->async_ping({}, [](beast::error_code) {});
      return watch_idle(connection);
    }
    // Closing the socket ends the read in flight; on_read_error reports the timeout.
    idle_timed_out_ = true;
    close_quietly();
  }

  // --- reading ---------------------------------------------------------------------------

  void do_read() {
    if (options_.decode) {
      ws_->async_read(buffer_, beast::bind_front_handler(&Session::on_read, this->shared_from_this()));
    } else {
      ws_->async_read_some(asio::buffer(discard_buffer_.get(), discard_size_),
                           beast::bind_front_handler(&Session::on_read, this->shared_from_this()));
    }
  }

  void on_read(beast::error_code ec, size_t bytes) {
    idle_activity_ = true;
    if (ec) return on_read_error(ec);
    bool go_on = true;
    if (ws_->got_text()) {
      // Text arrives whole when decoding, possibly in parts otherwise.
      const uint8_t* data = options_.decode ? static_cast<const uint8_t*>(buffer_.data().data())
                                            : discard_buffer_.get();
      if (text_.size() + bytes > 4096) return fail("protocol", "server text message over 4096 bytes");
      text_.append(reinterpret_cast<const char*>(data), bytes);
      if (options_.decode || ws_->is_message_done()) {
        go_on = on_text();
        text_.clear();
      }
    } else {
      const uint8_t* data = options_.decode ? static_cast<const uint8_t*>(buffer_.data().data())
                                            : discard_buffer_.get();
      go_on = on_binary(data, bytes);
    }
    if (options_.decode) buffer_.consume(buffer_.size());
    if (go_on) do_read();
  }

  // Returns whether to keep reading.
  bool on_text() {
    Result<ServerMessage> message = parse_server_message(text_);
    if (!message) {
      fail("protocol", message.status().message());
      return false;
    }
    if (const ServerHello* hello = std::get_if<ServerHello>(&*message)) {
      if (hello_seen_) {
        fail("protocol", "server sent a second hello");
        return false;
      }
      hello_seen_ = true;
      if (version_major(hello->version) != kPmVersionMajor) {
        fail("version", "server streams format version '" + hello->version +
                            "', this client reads " + std::to_string(kPmVersionMajor) + ".x");
        return false;
      }
      if (resuming_) {
        if (hello->from_batch != resume_batch_ || hello->finest_checksum != result_.hello.finest_checksum) {
          fail("protocol", "resumed stream does not continue: hello from_batch " +
                               std::to_string(hello->from_batch) + " (asked " +
                               std::to_string(resume_batch_) + ") or another checksum");
          return false;
        }
        return true;
      }
      result_.hello = *hello;
      if (result_.t_hello < 0) result_.t_hello = since_start();
      // A forced drop happens once per stream, at a byte chosen now that the size is known
      // (not again when a drop before the first batch starts the stream over).
      if (!drop_chosen_ && options_.drop_probability > 0 && hello->bytes > 1 &&
          std::uniform_real_distribution<double>(0, 1)(rng_) < options_.drop_probability) {
        drop_at_ = std::uniform_int_distribution<uint64_t>(1, hello->bytes - 1)(rng_);
      }
      drop_chosen_ = true;
      if (observer_) observer_->on_hello(*hello);
      return true;
    }
    const ServerEnd& end = std::get<ServerEnd>(*message);
    end_seen_ = true;
    result_.end_reason = end.reason;
    if (options_.again) return on_end_kept_open();
    return true;  // the close (code 1000) follows
  }

  // --- more streams on one connection (keep_open, PROTOCOL.md 6.7) ------------------------

  // The server's end finished this stream and left the WebSocket open: report the stream, then
  // ask for the next one on the same connection or close it. Returns whether to keep reading.
  bool on_end_kept_open() {
    result_.reusable = true;
    finish();  // done_ sees reusable unless the stream turned out bad
    if (!result_.reusable) return false;
    if (!options_.again()) {
      close_gracefully();
      // Read on until the server's close answers ours; without Beast reads, Beast's close
      // reads that answer itself (two readers would split it).
      return !raw_reads();
    }
    // A fresh stream: new decoder or counter, new result, times from now.
    t0_ = Clock::now();
    result_ = StreamResult();
    sink_.reset();
    connection_bytes_ = 0;
    drop_at_ = 0;
    drop_chosen_ = false;
    reconnects_in_row_ = 0;
    resuming_ = false;
    hello_seen_ = false;
    end_seen_ = false;
    finished_ = false;
    nlohmann::json msg = {{"type", "stream"}};
    if (request_.max_faces) msg["max_faces"] = *request_.max_faces;
    if (request_.max_error) msg["max_error"] = *request_.max_error;
    if (request_.max_bytes) msg["max_bytes"] = *request_.max_bytes;
    if (request_.rate > 0) msg["rate"] = request_.rate;
    // The next read starts once the message is written: the server sends nothing before it
    // has the message, and a read in flight beside the write left the write waiting for the
    // next keep-alive ping now and then (Boost 1.74).
    raw_reads_ = !options_.decode;  // Beast holds nothing unread now (see raw_read)
    write_text(msg.dump());
    return false;
  }

  // One text message out; the only writes of the client besides the close (Beast answers
  // pings itself), so at most one is in flight.
  void write_text(std::string text) {
    out_text_ = std::move(text);
    write_in_flight_ = true;
    ws_->text(true);
    ws_->async_write(asio::buffer(out_text_),
                     beast::bind_front_handler(&Session::on_write_text, this->shared_from_this()));
  }

  void on_write_text(beast::error_code ec, size_t) {
    write_in_flight_ = false;
    if (ec) return connection_lost("dropped", "connection lost: " + ec.message());
    if (close_wanted_) return close_gracefully();
    if (raw_reads()) return raw_resume();
    do_read();
  }

  // Closes the WebSocket with 1000 after the write in flight, if any.
  void close_gracefully() {
    close_wanted_ = true;
    if (write_in_flight_ || close_sent_ || !ws_) return;
    close_sent_ = true;
    ws_->async_close(websocket::close_code::normal,
                     [self = this->shared_from_this()](beast::error_code) { self->close_quietly(); });
  }

  uint64_t stream_bytes() const { return sink_.bytes(); }
  bool stream_complete() const { return sink_.complete(); }

  bool on_binary(const uint8_t* data, size_t size) {
    if (!hello_seen_) {
      fail("protocol", "server sent binary data before its hello");
      return false;
    }
    if (drop_at_ > 0 && result_.bytes + size >= drop_at_) {
      // Simulate a lost connection: this payload never arrived.
      drop_at_ = 0;
      ++result_.forced_drops;
      beast::error_code ignored;
      beast::get_lowest_layer(*ws_).socket().close(ignored);
      connection_lost("dropped", "connection closed on purpose (--drop)", /*at_once=*/true);
      return false;
    }
    if (result_.t_first_byte < 0) result_.t_first_byte = since_start();
    result_.bytes += size;
    connection_bytes_ += size;
    std::string kind;
    Result<PayloadEffect> fed = sink_.feed(data, size, &kind);
    if (!fed) {
      fail(kind, "stream of '" + request_.url.model + "': " + fed.status().message());
      return false;
    }
    const PayloadEffect& effect = *fed;
    if (effect.base && result_.t_base < 0) result_.t_base = since_start();
    if (effect.done && result_.t_end < 0) result_.t_end = since_start();
    if (observer_) observer_->on_payload(sink_.receiver(), effect, result_.bytes);
    return true;
  }

  void on_read_error(beast::error_code ec) {
    if (idle_timed_out_) ec = beast::error::timeout;
    if (ec == websocket::error::closed) {
      const websocket::close_reason& reason = ws_->reason();
      return on_server_close(int(reason.code), std::string(reason.reason.data(), reason.reason.size()));
    }
    // The end message was read: a missing close handshake loses nothing.
    if (end_seen_ || stream_complete()) return finish();
    if (ec == beast::error::timeout) {
      return connection_lost("timeout", "no data for " +
                                            std::to_string(options_.idle_timeout.count()) + " ms");
    }
    connection_lost("dropped", "connection lost: " + ec.message());
  }

  // The server's close frame, with its code and reason.
  void on_server_close(int code, const std::string& text) {
    if (code == websocket::close_code::normal && (end_seen_ || stream_complete())) return finish();
    if (code == websocket::close_code::going_away || code == websocket::close_code::internal_error ||
        code == websocket::close_code::normal) {
      // 1001 (shutting down) and 1011 (could not read the model) may be retried (6.5).
      return connection_lost("closed", "server closed the connection with code " +
                                           std::to_string(code) + " " + text);
    }
    fail("close_" + std::to_string(code), "server closed the stream with code " +
                                              std::to_string(code) + (text.empty() ? "" : ": " + text));
  }


  // --- discard reads without Beast (plain TCP, kept-open connections) --------------------
  //
  // A Beast read costs a composed operation, a strand hop and a copy out of its own buffer per
  // call, and each session's read buffer is one more place for the kernel to copy into: at a
  // thousand sessions those buffers no longer fit in the caches. Once the server's end message
  // has been read on a kept-open connection, Beast holds no unread byte (the server sends
  // nothing before the next stream message, but a keep-alive ping could go unanswered, which
  // costs nothing while stream messages reset the server's idle clock). From then on a discard
  // session waits until its socket is readable and reads it into a buffer of its thread,
  // following the frames with WsFrameReader. Writes (the stream message, pongs, pings, the
  // close) still go through Beast.

  struct RawHandler final : WsFrameReader::Handler {
    explicit RawHandler(Session& s) : session(s) {}
    bool on_data(WsFrameReader::Opcode op, const uint8_t* data, size_t size, bool done) override {
      stopped = !session.on_raw_data(op, data, size, done);
      return !stopped;
    }
    bool on_control(WsFrameReader::Opcode op, const uint8_t* payload, size_t size) override {
      stopped = !session.on_raw_control(op, payload, size);
      return !stopped;
    }
    Session& session;
    bool stopped = false;  // a handler said stop (also on the slice's last byte)
  };

  bool raw_reads() const { return !kTls && raw_reads_; }

  // Reads on: first what a stopped feed left over, then whatever the socket holds.
  void raw_resume() {
    if (!raw_pending_.empty()) {
      const std::string pending = std::move(raw_pending_);
      raw_pending_.clear();
      if (!raw_feed(reinterpret_cast<const uint8_t*>(pending.data()), pending.size())) return;
    }
    raw_read();
  }

  // Asio's epoll reactor is edge-triggered and a wait is never speculative: wait only after a
  // read found the socket empty, or bytes that came before the wait would wake nobody.
  void raw_wait() {
    beast::get_lowest_layer(*ws_).socket().async_wait(
        asio::socket_base::wait_read,
        [self = this->shared_from_this(), connection = connection_id_](beast::error_code ec) {
          if (connection != self->connection_id_) return;  // a connection since replaced
          if (ec) return self->on_read_error(ec);
          self->raw_read();
        });
  }

  void raw_read() {
    constexpr size_t kScratch = 64 * 1024;
    static thread_local std::unique_ptr<uint8_t[]> scratch(new uint8_t[kScratch]);
    const int fd = beast::get_lowest_layer(*ws_).socket().native_handle();
    idle_activity_ = true;
    // At most four reads a turn, then the other sessions'.
    for (int reads = 0; reads < 4; ++reads) {
      const ssize_t n = ::recv(fd, scratch.get(), kScratch, MSG_DONTWAIT);
      if (n == 0) return on_read_error(asio::error::eof);
      if (n < 0) {
        if (errno == EINTR) continue;
        if (errno == EAGAIN || errno == EWOULDBLOCK) break;
        return on_read_error(beast::error_code(errno, boost::system::system_category()));
      }
      if (!raw_feed(scratch.get(), size_t(n))) return;
      if (reads == 3) {  // more may be queued: come back after the others, without a wait
        return asio::post(strand_, [self = this->shared_from_this(), connection = connection_id_] {
          if (connection == self->connection_id_) self->raw_read();
        });
      }
    }
    raw_wait();
  }

  // Feeds bytes to the frame reader; false when reading stops here (the stream ended, failed
  // or dropped). Bytes after the point where a handler stopped are kept for raw_resume.
  bool raw_feed(const uint8_t* data, size_t size) {
    RawHandler handler(*this);
    Result<size_t> used = raw_frames_.feed(data, size, handler);
    if (!used) {
      fail("protocol", "stream of '" + request_.url.model + "': " + used.status().message());
      return false;
    }
    if (!handler.stopped) return true;
    raw_pending_.assign(reinterpret_cast<const char*>(data) + *used, size - *used);
    return false;
  }

  bool on_raw_data(WsFrameReader::Opcode op, const uint8_t* data, size_t size, bool done) {
    if (op == WsFrameReader::Opcode::kBinary) return on_binary(data, size);
    if (text_.size() + size > 4096) {
      fail("protocol", "server text message over 4096 bytes");
      return false;
    }
    text_.append(reinterpret_cast<const char*>(data), size);
    if (!done) return true;
    const bool go_on = on_text();
    text_.clear();
    return go_on;
  }

  bool on_raw_control(WsFrameReader::Opcode op, const uint8_t* payload, size_t size) {
    if (op == WsFrameReader::Opcode::kPing) {
      ws_->async_pong(websocket::ping_data(reinterpret_cast<const char*>(payload), size),
                      [](beast::error_code) {});
      return true;
    }
    if (op == WsFrameReader::Opcode::kPong) return true;
    // A close: its code (none given: 1005) and reason; the connection ends with it.
    const int code = size >= 2 ? payload[0] << 8 | payload[1] : 1005;
    const std::string text = size > 2 ? std::string(reinterpret_cast<const char*>(payload) + 2, size - 2) : "";
    on_server_close(code, text);
    return false;
  }

  // --- resuming and ending ---------------------------------------------------------------

  // A connection ended before the stream did: resume on a new one, or give up.
  void connection_lost(const std::string& kind, const std::string& message, bool at_once = false) {
    if (connection_bytes_ > 0) reconnects_in_row_ = 0;
    if (stream_complete()) return finish();
    if (++reconnects_in_row_ > options_.max_reconnects) {
      return fail(kind, message + " (gave up after " + std::to_string(options_.max_reconnects) +
                            " reconnections without progress)");
    }
    const bool has_base = sink_.has_base();
    const bool boundary = sink_.at_chunk_boundary();
    const uint32_t batches = sink_.batches();
    // from_batch=0 would be a valid resume too, but pmstream-server (stream_cursor.cpp) takes
    // it for a fresh stream and sends the signature again; before the first batch, starting
    // over costs only the base mesh.
    if (has_base && boundary && batches > 0) {
      // The decoder keeps its state; the next connection continues the stream (6.3).
      resuming_ = true;
      resume_batch_ = batches;
      ++result_.resumes;
    } else {
      // Nothing resumable yet: start over with a fresh decoder.
      resuming_ = false;
      sink_.reset();
    }
    if (request_.max_bytes && stream_bytes() >= *request_.max_bytes) return finish();
    // Deliberate drops reconnect at once; real failures back off a little.
    const auto delay = std::chrono::milliseconds(at_once ? 0 : 50 * reconnects_in_row_);
    timer_.expires_after(delay);
    timer_.async_wait([self = this->shared_from_this()](beast::error_code) {
      self->ws_.reset();
      self->do_connect();
    });
  }

  void finish() {
    if (finished_) return;
    finished_ = true;
    result_.complete = stream_complete();
    if (!result_.complete && result_.end_reason == "complete") {
      result_.status = Status::parse_error("server said the stream was complete before its DONE chunk");
      result_.error_kind = "protocol";
      result_.reusable = false;
    }
    if (result_.t_end < 0) result_.t_end = since_start();
    sink_.fill_counts(&result_);
    if (!result_.reusable) close_quietly();
    done_(result_, sink_.receiver());
  }

  void fail(const std::string& kind, const std::string& message) {
    if (finished_) return;
    finished_ = true;
    set_failure(&result_, kind, message);
    sink_.fill_counts(&result_);
    close_quietly();
    done_(result_, sink_.receiver());
  }

  void close_quietly() {
    if (!ws_) return;
    beast::error_code ignored;
    beast::get_lowest_layer(*ws_).socket().close(ignored);
  }

  asio::strand<asio::io_context::executor_type> strand_;
  ssl::context* tls_;
  StreamRequest request_;
  SessionOptions options_;
  StreamObserver* observer_;
  StreamDone done_;
  tcp::resolver resolver_;
  asio::steady_timer timer_;
  asio::steady_timer idle_timer_;  // discard mode: idle timeout and keep-alive pings
  std::mt19937_64 rng_;
  std::optional<Ws> ws_;
  websocket::response_type response_;
  beast::flat_buffer buffer_;                            // decode mode: one whole message
  std::unique_ptr<uint8_t[]> discard_buffer_;  // discard mode: slices of messages
  size_t discard_size_ = 0;
  std::string text_;
  PayloadSink sink_;
  StreamResult result_;
  Clock::time_point t0_;
  uint64_t connection_bytes_ = 0;
  uint64_t drop_at_ = 0;  // stream byte at which to drop the connection (0: never)
  bool drop_chosen_ = false;  // this stream's drop_at_ has been drawn
  uint32_t reconnects_in_row_ = 0;
  uint32_t resume_batch_ = 0;
  uint32_t connection_id_ = 0;  // counts connections, so a tick of an old one does nothing
  bool idle_activity_ = false;  // a byte since the last idle tick
  bool idle_pinged_ = false;    // the last tick sent a ping
  bool idle_timed_out_ = false;
  bool resuming_ = false;
  bool hello_seen_ = false;
  bool end_seen_ = false;
  bool finished_ = false;
  bool raw_reads_ = false;     // discard reads without Beast (raw_read)
  WsFrameReader raw_frames_;
  std::string raw_pending_;    // bytes after the point where a raw feed stopped
  std::string out_text_;  // the stream message being written
  bool write_in_flight_ = false;
  bool close_wanted_ = false;
  bool close_sent_ = false;
};

}  // namespace session_detail
}  // namespace pm::net
