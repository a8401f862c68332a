// The WebSocket stream session as a template over its transport (plain TCP with zero-copy
// sends, or TLS). Included only by ws_session_tcp.cpp and ws_session_tls.cpp, one
// instantiation each, so that the two heavy Beast instantiations compile in parallel.
#pragma once

#include "server/net/ws_session.h"

#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>
#include <type_traits>
#include <nlohmann/json.hpp>

#include "server/net/hello_text.h"
#include "server/net/log.h"
#include "server/net/rate_limiter.h"
#include "server/net/stream_cursor.h"
#include "server/net/stream_image.h"
#include "server/net/tcp_rate.h"
#include "server/net/zero_copy_stream.h"

namespace pm {
namespace ws_detail {

namespace beast = boost::beast;
namespace net = boost::asio;
namespace websocket = beast::websocket;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

inline constexpr size_t kMaxClientMessageBytes = 4096;

inline double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

template <class NextLayer>
class WsSession : public Stoppable, public std::enable_shared_from_this<WsSession<NextLayer>> {
 public:
  WsSession(NextLayer&& stream, HttpRequest req, UpgradedStream request,
            std::shared_ptr<ServerContext> ctx)
      : ws_(std::move(stream)),
        executor_(ws_.get_executor()),
        req_(std::move(req)),
        ctx_(std::move(ctx)),
        model_(request.model),
        cursor_(request.model, request.query.from_batch, request.query.limits),
        from_batch_(request.query.from_batch.value_or(0)),
        client_rate_(request.query.rate),
        keep_open_(request.query.keep_open),
        slot_(std::move(request.slot)),
        peer_(std::move(request.peer)),
        accepted_(request.accepted),
        timer_(executor_) {
    ctx_->metrics.sessions_active.fetch_add(1, std::memory_order_relaxed);
  }

  ~WsSession() override {
    ctx_->metrics.sessions_active.fetch_sub(1, std::memory_order_relaxed);
    if (registry_id_) ctx_->registry.remove(registry_id_);
    log_stream_end();
  }

  void run() {
    registry_id_ = ctx_->registry.add(this->weak_from_this());
    // The WebSocket timeouts take over from the HTTP ones: handshake for the upgrade and the
    // close, idle with keep-alive pings (a peer that answers nothing is dropped).
    beast::get_lowest_layer(ws_).expires_never();
    websocket::stream_base::timeout timeout;
    timeout.handshake_timeout = ctx_->options.handshake_timeout;
    timeout.idle_timeout = ctx_->options.idle_timeout;
    timeout.keep_alive_pings = true;
    ws_.set_option(timeout);
    ws_.set_option(websocket::stream_base::decorator(
        [](websocket::response_type& res) { res.set(http::field::server, "pmstream-server"); }));
    ws_.read_message_max(kMaxClientMessageBytes);
    ws_.auto_fragment(false);  // one WebSocket frame per write, sent from the model buffer as is
    bucket_.set_rate(effective_rate(client_rate_, ctx_->options.rate_limit), Clock::now());
    // The 101, the hello and the opening frame go out together: corked until the base mesh is
    // written or the session waits (a rate cap, a failed handshake: the socket then closes).
    cork(true);
    ws_.async_accept(req_, beast::bind_front_handler(&WsSession::on_accept, this->shared_from_this()));
  }

  void shutdown() override {
    net::post(executor_, [self = this->shared_from_this()] {
      self->close_with(websocket::close_code::going_away, "server shutting down", "shutdown");
    });
  }

 private:
  void on_accept(beast::error_code ec) {
    req_ = {};  // the upgrade request is not needed any more
    if (ec) return fail(ec, "accept");
    upgraded_ = true;
    upgraded_at_ = Clock::now();
    ctx_->metrics.sessions_total.fetch_add(1, std::memory_order_relaxed);
    ctx_->metrics.handshake_seconds.observe(seconds_since(accepted_));
    stream_start_ = upgraded_at_;
    send_hello();
  }

  void send_hello() {
    hello_text(text_, model_->hello_prefix, from_batch_, bucket_.rate());
    image_armed_ = arm_stream_image();
    write_text();
  }

  // A stream that nothing shapes (from the start, no limits, no rate cap, not paused or
  // stopped) on a link that delivers a whole frame in frame_time goes out as the model's stream
  // image behind its hello, in one write: a sendfile or a few instead of a write, a handler and
  // a frame header per frame. The frames and the end message are the ones the frame-by-frame
  // path sends on such a link.
  bool arm_stream_image() {
    if constexpr (std::is_same_v<NextLayer, ZeroCopyTcpStream>) {
      const StreamImage* image = model_->image.get();
      if (image == nullptr || image->max_frame_bytes != ctx_->options.max_frame_bytes) return false;
      if (cursor_.resumed() || cursor_.bytes_sent() != 0 || cursor_.has_limits() ||
          bucket_.rate() != 0 || paused_ || stop_requested_ || close_code_ || closing_) {
        return false;
      }
      // The image holds the frames of a fast link; a link that is slow or not measured yet
      // (the first stream of a connection) gets frames that double (start_next_write).
      const uint64_t max_frame = ctx_->options.max_frame_bytes;
      if (max_frame > 0 && link_bytes() < max_frame) return false;
      return ws_.next_layer().arm_tail(image, text_.data());
    }
    return false;
  }

  // Whatever changes the plan (a control message, a close) ends the image at a frame boundary.
  void stop_stream_image() {
    if constexpr (std::is_same_v<NextLayer, ZeroCopyTcpStream>) {
      if (image_armed_) ws_.next_layer().stop_tail();
    }
  }

  // Books what the hello's write sent of the stream image (`sent` bytes of it) as the frame by
  // frame path would have: the cursor, the counters, the base latency, and the end when the
  // image went out whole. A stopped image leaves the rest to start_next_write.
  void account_stream_image(uint64_t sent, bool by_sendfile) {
    const StreamImage& image = *model_->image;
    uint64_t payload = 0;
    const uint32_t batches_before = cursor_.batches_sent();
    for (const StreamImage::Frame& f : image.frames) {
      if (f.image_end > sent) break;
      cursor_.sent(StreamFrame{f.first_unit, f.end_unit, model_->unit_data(f.first_unit), f.payload});
      payload += f.payload;
      if (f.first_unit <= 1 && f.end_unit > 1) {
        ctx_->metrics.base_latency_seconds.observe(seconds_since(stream_start_));
      }
    }
    ctx_->metrics.bytes_sent_total.fetch_add(payload, std::memory_order_relaxed);
    if (by_sendfile) ctx_->metrics.sendfile_bytes_total.fetch_add(payload, std::memory_order_relaxed);
    ctx_->metrics.batches_sent_total.fetch_add(cursor_.batches_sent() - batches_before,
                                               std::memory_order_relaxed);
    if (sent == image.size()) {
      mark_ended("complete");
      ctx_->metrics.streams_image_total.fetch_add(1, std::memory_order_relaxed);
    }
  }

  void write_text() {
    if (!image_armed_) cork(true);  // an image's tail goes with MSG_MORE, in full segments
    write_in_flight_ = true;
    ws_.text(true);
    ws_.async_write(net::buffer(text_),
                    beast::bind_front_handler(&WsSession::on_write_text, this->shared_from_this()));
  }

  void on_write_text(beast::error_code ec, size_t) {
    write_in_flight_ = false;
    if constexpr (std::is_same_v<NextLayer, ZeroCopyTcpStream>) {
      if (image_armed_) {
        image_armed_ = false;
        const bool by_sendfile = ws_.next_layer().tail_by_sendfile();
        const uint64_t sent = ws_.next_layer().take_tail();
        if (!ec) account_stream_image(sent, by_sendfile);
      }
    }
    if (ec) return fail(ec, "write");
    if (!reading_) {
      reading_ = true;
      do_read();
    }
    if (ending_ && restart_ && !close_code_ && !closing_) return start_next_stream();
    // keep_open: after `end` the connection waits for a `stream` message or the client's close.
    if (ending_ && !close_code_ && !keep_open_) close_code_ = websocket::close_code::normal;
    send_next();
  }

  // Starts the next write if nothing stops it, and pushes out what the socket holds back when
  // nothing follows at once (see cork()).
  void send_next() {
    start_next_write();
    if (!write_in_flight_) cork(false);
  }

  // TCP_CORK while writes follow each other without a wait: the kernel then sends the frames
  // of a burst in full segments instead of a segment (and, over loopback, a receive and an
  // ACK) per frame; frames and their order are the same. Uncorked (the rest pushed out at
  // once) after the base mesh and whenever the session stops writing: a rate wait, a pause,
  // after `end`, before the close.
  void cork(bool on) {
    if (corked_ == on) return;
    corked_ = on;
    const int value = on ? 1 : 0;
    ::setsockopt(beast::get_lowest_layer(ws_).socket().native_handle(), IPPROTO_TCP, TCP_CORK,
                 &value, sizeof value);
  }

  // What the connection delivers in options.frame_time, by the kernel's delivery-rate estimate
  // (the one BBR paces by, measured from the ACKs of the stream's own bytes): 0 while unknown,
  // before any of this connection's bytes were acknowledged.
  uint64_t link_bytes() {
    if (ctx_->options.frame_time.count() == 0) return 0;
    const double rate = double(tcp_delivery_rate(beast::get_lowest_layer(ws_).socket().native_handle()));
    const double seconds = std::chrono::duration<double>(ctx_->options.frame_time).count();
    return uint64_t(std::min(rate * seconds, 1e15));
  }

  // One write in flight, pause, rate, limits.
  void start_next_write() {
    // Before on_accept (a shutdown can arrive while the 101 is still being written) nothing
    // may be written, not even the close: on_accept calls this again.
    if (!upgraded_) return;
    if (write_in_flight_ || closing_) return;
    if (close_code_) return do_close();
    if (ending_ || paused_ || timer_pending_) return;
    if (stop_requested_) return send_end("stopped");
    StreamFrame frame;
    const uint64_t opening = model_->unit_begin[model_->batch_unit(0)];
    const uint64_t max_frame = ctx_->options.max_frame_bytes;
    uint64_t budget = frame_budget(max_frame, bucket_.rate(), cursor_.bytes_sent(), opening);
    switch (cursor_.next(&frame, budget)) {
      case StreamCursor::Next::kComplete: return send_end("complete");
      case StreamCursor::Next::kLimit: return send_end("limit");
      case StreamCursor::Next::kFrame: break;
    }
    // A frame that doubling keeps short of the rest of the stream may grow to what the link
    // delivers in frame_time (the opening frame is signature + HEAD + BASE whatever the budget),
    // unless the rate cap is what bounds it (then the link's rate is not asked).
    const bool capped_by_rate = bucket_.rate() > 0 && budget >= bucket_.rate() / 10;
    if (frame.first_unit > 0 && frame.end_unit < model_->units() && budget < max_frame &&
        !capped_by_rate) {
      const uint64_t link = link_bytes();
      if (link > budget) {
        budget = frame_budget(max_frame, bucket_.rate(), cursor_.bytes_sent(), opening, link);
        cursor_.next(&frame, budget);  // still a frame: one at least as long as before
      }
    }
    const Clock::time_point now = Clock::now();
    const Clock::duration wait = bucket_.delay(frame.size, now);
    if (wait > Clock::duration::zero()) {
      timer_pending_ = true;
      timer_.expires_after(wait);
      timer_.async_wait(beast::bind_front_handler(&WsSession::on_timer, this->shared_from_this()));
      return;
    }
    bucket_.consume(frame.size, now);
    frame_ = frame;
    cork(true);
    write_in_flight_ = true;
    ctx_->metrics.bytes_in_flight.fetch_add(int64_t(frame.size), std::memory_order_relaxed);
    ws_.binary(true);
    // A slice of the shared model buffer: no copy, and nothing queued behind it.
    ws_.async_write(net::buffer(frame.data, frame.size),
                    beast::bind_front_handler(&WsSession::on_write_frame, this->shared_from_this()));
  }

  void on_timer(beast::error_code) {
    timer_pending_ = false;
    send_next();  // also after a cancel: the rate, a pause or a close changed what comes next
  }

  void on_write_frame(beast::error_code ec, size_t) {
    write_in_flight_ = false;
    ctx_->metrics.bytes_in_flight.fetch_sub(int64_t(frame_.size), std::memory_order_relaxed);
    if (ec) return fail(ec, "write");
    const uint32_t batches_before = cursor_.batches_sent();
    cursor_.sent(frame_);
    ctx_->metrics.bytes_sent_total.fetch_add(frame_.size, std::memory_order_relaxed);
    ctx_->metrics.batches_sent_total.fetch_add(cursor_.batches_sent() - batches_before,
                                               std::memory_order_relaxed);
    if (frame_.first_unit <= 1 && frame_.end_unit > 1) {
      ctx_->metrics.base_latency_seconds.observe(seconds_since(stream_start_));
      cork(false);  // the base mesh goes out now, the rest of the stream may group behind it
    }
    send_next();
  }

  void send_end(const char* reason) {
    mark_ended(reason);
    text_ = stream_end_text(reason, cursor_.bytes_sent(), cursor_.batches_sent(),
                            cursor_.next_batch());
    write_text();
  }

  void mark_ended(const char* reason) {
    ending_ = true;
    ended_at_ = Clock::now();
    outcome_ = reason;
    if (outcome_ == "complete") {
      ctx_->metrics.streams_completed_total.fetch_add(1, std::memory_order_relaxed);
    }
  }

  // Ends the session with `code` once the write in flight (if any) is done.
  void close_with(websocket::close_code code, const char* reason, const char* outcome) {
    if (closing_ || close_code_) return;
    stop_stream_image();
    close_code_ = code;
    close_reason_ = reason;
    if (!ending_ || outcome_.empty()) outcome_ = outcome;
    timer_.cancel();
    send_next();
  }

  void do_close() {
    closing_ = true;
    ws_.async_close(websocket::close_reason(*close_code_, close_reason_),
                    beast::bind_front_handler(&WsSession::on_close, this->shared_from_this()));
    // Uncorked after the close frame is started: Asio writes it at once when the socket has
    // room, so the end message and the close go out in one segment (else it follows uncorked).
    cork(false);
  }

  void on_close(beast::error_code ec) {
    if (ec && ec != net::error::operation_aborted) fail(ec, "close");
  }

  void do_read() {
    ws_.async_read(buffer_, beast::bind_front_handler(&WsSession::on_read, this->shared_from_this()));
  }

  void on_read(beast::error_code ec, size_t) {
    if (ec) {
      // The peer is gone, or Beast closed it (1009, timeout): no more writes either.
      if (ec == websocket::error::message_too_big) {
        ctx_->metrics.count_error(ErrorKind::kMessageTooBig);
        set_outcome("message_too_big");
      } else if (ec == beast::error::timeout) {
        ctx_->metrics.count_error(ErrorKind::kIdleTimeout);
        set_outcome("idle_timeout");
      } else if (ec == websocket::error::closed) {
        set_outcome("client_closed");
      } else if (!closing_) {
        fail(ec, "read");
      }
      closing_ = true;
      timer_.cancel();
      return;
    }
    if (closing_) return;
    if (ws_.got_binary()) {
      ctx_->metrics.count_error(ErrorKind::kBinaryFrame);
      return close_with(websocket::close_code::unknown_data, "binary frames are not accepted",
                        "binary_frame");
    }
    const auto* data = static_cast<const char*>(buffer_.data().data());
    json msg = json::parse(data, data + buffer_.size(), nullptr, false);
    buffer_.consume(buffer_.size());
    if (msg.is_discarded() || !msg.is_object() || !msg.contains("type") ||
        !msg["type"].is_string()) {
      ctx_->metrics.count_error(ErrorKind::kBadJson);
      return close_with(websocket::close_code::bad_payload,
                        "expected a JSON object with a string \"type\"", "bad_json");
    }
    if (const char* error = handle_message(msg)) {
      ctx_->metrics.count_error(ErrorKind::kBadMessage);
      return close_with(websocket::close_code::policy_error, error, "bad_message");
    }
    do_read();
  }

  // Applies a control message; returns the reason text of a 1008 close, or null.
  const char* handle_message(const json& msg) {
    stop_stream_image();  // every message changes what comes next
    const std::string& type = msg["type"].get_ref<const std::string&>();
    if (type == "pause") {
      paused_ = true;
    } else if (type == "resume") {
      paused_ = false;
      send_next();
    } else if (type == "stop") {
      stop_requested_ = true;
      send_next();
    } else if (type == "rate") {
      const auto it = msg.find("bytes_per_s");
      if (it == msg.end() || !it->is_number_unsigned()) {
        return "rate needs bytes_per_s, a whole number >= 0";
      }
      client_rate_ = it->get<uint64_t>();
      bucket_.set_rate(effective_rate(client_rate_, ctx_->options.rate_limit), Clock::now());
      timer_.cancel();  // a wait computed at the old rate
    } else if (type == "limit") {
      StreamLimits limits;
      if (const char* error = parse_limits(msg, &limits)) return error;
      cursor_.update_limits(limits);
      send_next();
    } else if (type == "stream") {
      if (!keep_open_) return "stream needs a connection opened with keep_open=1";
      StreamQuery next;
      if (const char* error = parse_stream_message(msg, &next)) return error;
      restart_ = next;  // a later stream message replaces one still waiting
      if (!ending_) {
        // A stream is under way: it ends first, with "stopped" after the frame in progress.
        stop_requested_ = true;
        paused_ = false;
        timer_.cancel();
        send_next();
      } else if (!write_in_flight_ && !closing_ && !close_code_) {
        start_next_stream();
      }  // else the end is being written: on_write_text starts the next stream
    } else {
      return "unknown message type";
    }
    return nullptr;
  }

  // The stop limits of a `limit` or `stream` message (any subset): the reason text of a 1008,
  // or null.
  static const char* parse_limits(const json& msg, StreamLimits* limits) {
    for (const char* name : {"max_faces", "max_bytes"}) {
      const auto it = msg.find(name);
      if (it == msg.end()) continue;
      if (!it->is_number_unsigned()) return "max_faces and max_bytes must be whole numbers >= 0";
      (std::string_view(name) == "max_faces" ? limits->max_faces : limits->max_bytes) =
          it->get<uint64_t>();
    }
    const auto e = msg.find("max_error");
    if (e != msg.end()) {
      if (!e->is_number() || !std::isfinite(e->get<double>()) || e->get<double>() < 0) {
        return "max_error must be a number >= 0";
      }
      limits->max_error = e->get<double>();
    }
    return nullptr;
  }

  // The fields of a `stream` message (PROTOCOL.md 6.7): the reason text of a 1008, or null.
  const char* parse_stream_message(const json& msg, StreamQuery* out) const {
    if (const char* error = parse_limits(msg, &out->limits)) return error;
    for (const char* name : {"rate", "from_batch"}) {
      const auto it = msg.find(name);
      if (it == msg.end()) continue;
      if (!it->is_number_unsigned()) return "rate and from_batch must be whole numbers >= 0";
      const uint64_t v = it->get<uint64_t>();
      if (std::string_view(name) == "rate") {
        out->rate = v;
      } else {
        // Not cut to 32 bits: 2^32 + 1 would otherwise resume at batch 1.
        if (v > std::numeric_limits<uint32_t>::max()) return "from_batch beyond the model's batches";
        out->from_batch = uint32_t(v);
      }
    }
    const auto c = msg.find("checksum");
    if (c != msg.end()) {
      const std::string* text = c->is_string() ? &c->get_ref<const std::string&>() : nullptr;
      if (!text || text->size() != 8 ||
          text->find_first_not_of("0123456789abcdefABCDEF") != std::string::npos) {
        return "checksum must be 8 hex digits";
      }
      out->checksum = uint32_t(std::stoul(*text, nullptr, 16));
    }
    if (out->from_batch && !out->checksum) return "from_batch needs checksum";
    switch (check_resume(*out, model_->header.finest_checksum, model_->header.batch_count)) {
      case ResumeRefusal::kNone:
        return nullptr;
      case ResumeRefusal::kChecksumMismatch:
        return "checksum does not match the model";
      case ResumeRefusal::kBeyondLastBatch:
        return "from_batch beyond the model's batches";
    }
    return nullptr;
  }

  // Starts the stream a `stream` message asked for, once the previous one's end is written:
  // a fresh cursor, limits, rate cap and pause state, then a new hello.
  void start_next_stream() {
    const StreamQuery next = *restart_;
    restart_.reset();
    log_stream_end();
    ctx_->metrics.streams_reused_total.fetch_add(1, std::memory_order_relaxed);
    ++stream_index_;
    stream_start_ = Clock::now();
    ended_at_.reset();
    cursor_ = StreamCursor(model_, next.from_batch, next.limits);
    from_batch_ = next.from_batch.value_or(0);
    client_rate_ = next.rate;
    bucket_ = TokenBucket();
    bucket_.set_rate(effective_rate(client_rate_, ctx_->options.rate_limit), stream_start_);
    outcome_.clear();
    ending_ = false;
    stop_requested_ = false;
    paused_ = false;
    send_hello();
  }

  // One session_end line and one stream_seconds sample per stream: when the next stream on the
  // connection starts, or when the session goes. Without keep_open (and for a stream cut off
  // before its end) the stream lasts until the connection is gone, close handshake included;
  // with keep_open it ends with its end message. duration_ms of the first stream counts from
  // the TCP accept, of later ones from their stream message.
  void log_stream_end() {
    const Clock::time_point end = keep_open_ && ended_at_ ? *ended_at_ : Clock::now();
    if (upgraded_) {
      ctx_->metrics.stream_seconds.observe(std::chrono::duration<double>(end - stream_start_).count());
    }
    if (!log_enabled(LogLevel::kInfo)) return;
    const Clock::time_point start = stream_index_ == 1 ? accepted_ : stream_start_;
    char fields[352];
    std::snprintf(fields, sizeof fields,
                  "model=%s peer=%s bytes=%llu batches=%u from_batch=%u next_batch=%u "
                  "rate=%llu duration_ms=%.1f outcome=%s stream=%u",
                  model_->id.c_str(), peer_.c_str(),
                  static_cast<unsigned long long>(cursor_.bytes_sent()), cursor_.batches_sent(),
                  from_batch_, cursor_.next_batch(), static_cast<unsigned long long>(bucket_.rate()),
                  std::chrono::duration<double>(end - start).count() * 1e3,
                  outcome_.empty() ? "dropped" : outcome_.c_str(), stream_index_);
    log_event(LogLevel::kInfo, "session_end", fields);
  }

  void set_outcome(const char* outcome) {
    if (outcome_.empty() || (!ending_ && !close_code_)) outcome_ = outcome;
  }

  void fail(beast::error_code ec, const char* what) {
    if (ec == net::error::operation_aborted) return;
    ctx_->metrics.count_error(ErrorKind::kIo);
    if (outcome_.empty() || !ending_) outcome_ = std::string(what) + "_error";
    closing_ = true;
    timer_.cancel();
    log_event(LogLevel::kDebug, "session_io_error",
              "model=" + model_->id + " peer=" + peer_ + " op=" + what +
                  " error=" + log_value(ec.message()));
  }

  websocket::stream<NextLayer> ws_;
  SessionExecutor executor_;
  HttpRequest req_;
  std::shared_ptr<ServerContext> ctx_;
  std::shared_ptr<const Model> model_;
  StreamCursor cursor_;
  uint32_t from_batch_ = 0;
  uint64_t client_rate_ = 0;
  bool keep_open_ = false;  // keep_open=1: `stream` messages may follow each `end`
  StreamSlot slot_;
  std::string peer_;
  Clock::time_point accepted_;
  Clock::time_point upgraded_at_{};
  Clock::time_point stream_start_{};  // upgrade, or the stream message of a later stream
  std::optional<Clock::time_point> ended_at_;  // when the end message was started
  uint32_t stream_index_ = 1;                  // 1-based, on this connection
  std::optional<StreamQuery> restart_;          // asked for by a stream message, not started
  uint64_t registry_id_ = 0;

  beast::flat_buffer buffer_{kMaxClientMessageBytes + 64};  // control messages only
  std::string text_;  // the hello or end message being written
  StreamFrame frame_;  // the binary frame being written
  TokenBucket bucket_;
  SessionTimer timer_;
  std::optional<websocket::close_code> close_code_;
  const char* close_reason_ = "";
  std::string outcome_;
  bool upgraded_ = false;
  bool reading_ = false;
  bool write_in_flight_ = false;
  bool corked_ = false;  // TCP_CORK is on (see cork())
  bool image_armed_ = false;  // the hello's write carries the stream image (arm_stream_image)
  bool timer_pending_ = false;
  bool paused_ = false;
  bool stop_requested_ = false;
  bool ending_ = false;   // the end message is out or on its way
  bool closing_ = false;  // the close is under way or the connection is gone
};

}  // namespace ws_detail
}  // namespace pm
