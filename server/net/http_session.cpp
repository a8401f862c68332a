#include "server/net/http_session.h"

#include <boost/asio/dispatch.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <cstdio>
#include <optional>

#include "server/net/http_routes.h"
#include "server/net/log.h"
#include "server/net/model_id.h"
#include "server/net/origin_policy.h"
#include "server/net/session_stream.h"
#include "server/net/stream_query.h"
#include "server/net/ws_session.h"
#include "server/net/zero_copy_stream.h"

namespace pm {
namespace {

namespace beast = boost::beast;
namespace net = boost::asio;
namespace ssl = boost::asio::ssl;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;
using SslStream = beast::ssl_stream<SessionStream>;
// Plain HTTP writes a model's bytes (the .pm route) by sendfile from its file, as nginx does.
using PlainStream = ZeroCopyTcpStream;

template <class Stream>
constexpr bool kIsTls = std::is_same_v<Stream, SslStream>;
// Where GET / leads when the server has a viewer (--web).
constexpr std::string_view kViewerPage = "viewer/index.html";

template <class Stream>
class HttpSession : public Stoppable, public std::enable_shared_from_this<HttpSession<Stream>> {
 public:
  // Plain: takes the stream and whatever detection already read.
  HttpSession(SessionStream&& stream, beast::flat_buffer&& buffer,
              std::shared_ptr<ServerContext> ctx, std::string peer, std::string address,
              Clock::time_point accepted)
    requires(!kIsTls<Stream>)
      : stream_(std::move(stream), nullptr, ctx->metrics,
                ctx->options.sendfile == SendfileMode::kAuto ? ctx->options.sendfile_sessions : 0),
        executor_(stream_.get_executor()), write_timer_(executor_), buffer_(std::move(buffer)),
        ctx_(std::move(ctx)), peer_(std::move(peer)), address_(std::move(address)),
        accepted_(accepted) {}
  // TLS: wraps the stream; the handshake starts with the bytes detection read.
  HttpSession(SessionStream&& stream, beast::flat_buffer&& buffer,
              std::shared_ptr<ServerContext> ctx, std::string peer, std::string address,
              Clock::time_point accepted)
    requires(kIsTls<Stream>)
      : stream_(std::move(stream), *ctx->tls), executor_(stream_.get_executor()),
        write_timer_(executor_), buffer_(std::move(buffer)), ctx_(std::move(ctx)), peer_(std::move(peer)),
        address_(std::move(address)), accepted_(accepted) {}

  ~HttpSession() override {
    if (registry_id_) ctx_->registry.remove(registry_id_);
  }

  void run() {
    registry_id_ = ctx_->registry.add(this->weak_from_this());
    if constexpr (kIsTls<Stream>) {
      beast::get_lowest_layer(stream_).expires_after(ctx_->options.handshake_timeout);
      stream_.async_handshake(
          ssl::stream_base::server, buffer_.data(),
          beast::bind_front_handler(&HttpSession::on_handshake, this->shared_from_this()));
    } else {
      do_read();
    }
  }

  void shutdown() override {
    net::post(executor_, [self = this->shared_from_this()] {
      if (self->upgraded_) return;  // the stream belongs to a WebSocket session now
      self->stopping_ = true;
      beast::error_code ec;
      beast::get_lowest_layer(self->stream_).socket().shutdown(tcp::socket::shutdown_both, ec);
      beast::get_lowest_layer(self->stream_).close();
    });
  }

 private:
  void on_handshake(beast::error_code ec, size_t used) {
    if (ec) {
      ctx_->metrics.count_error(ec == beast::error::timeout ? ErrorKind::kHandshakeTimeout
                                                            : ErrorKind::kTls);
      log_event(LogLevel::kDebug, "tls_handshake_failed",
                "peer=" + peer_ + " error=" + log_value(ec.message()));
      return;
    }
    buffer_.consume(used);
    do_read();
  }

  void do_read() {
    if (stopping_) return;
    parser_.emplace();
    parser_->header_limit(kMaxRequestHeaderBytes);
    parser_->body_limit(kMaxRequestBodyBytes);
    // The whole request must arrive within the handshake timeout (slowloris).
    beast::get_lowest_layer(stream_).expires_after(ctx_->options.handshake_timeout);
    http::async_read(stream_, buffer_, *parser_,
                     beast::bind_front_handler(&HttpSession::on_read, this->shared_from_this()));
  }

  void on_read(beast::error_code ec, size_t) {
    if (ec == http::error::end_of_stream) return do_eof();
    // The refusals below answer a request that was not read: none of the previous request's
    // headers (its Origin, its HTTP version) may shape their reply.
    if (ec) req_ = {};
    if (ec == beast::error::timeout) {
      ctx_->metrics.count_error(ErrorKind::kHandshakeTimeout);
      log_event(LogLevel::kDebug, "request_timeout", "peer=" + peer_);
      return;  // tcp_stream closed the socket
    }
    if (ec == http::error::header_limit) {
      return send_reply(text_reply(http::status::request_header_fields_too_large,
                                   "request header over " + std::to_string(kMaxRequestHeaderBytes) +
                                       " bytes", ErrorKind::kMessageTooBig),
                        false, false);
    }
    if (ec == http::error::body_limit) {
      return send_reply(text_reply(http::status::payload_too_large,
                                   "request body over " + std::to_string(kMaxRequestBodyBytes) +
                                       " bytes", ErrorKind::kMessageTooBig),
                        false, false);
    }
    if (ec) {
      if (ec == net::error::operation_aborted || ec == net::error::eof ||
          ec == net::error::connection_reset || ec == net::ssl::error::stream_truncated) {
        return;
      }
      if (ec.category() == http::make_error_code(http::error::end_of_stream).category()) {
        // A malformed request: say so, then hang up.
        return send_reply(text_reply(http::status::bad_request, "malformed HTTP request: " +
                                     ec.message(), ErrorKind::kBadRequest), false, false);
      }
      ctx_->metrics.count_error(ErrorKind::kIo);
      return;
    }
    ctx_->metrics.http_requests_total.fetch_add(1, std::memory_order_relaxed);
    req_ = parser_->release();
    parser_.reset();
    if (beast::websocket::is_upgrade(req_)) return handle_upgrade();
    handle_request();
  }

  void handle_request() {
    const RequestTarget target = split_target(std::string_view(req_.target().data(), req_.target().size()));
    const Route route = match_route(req_.method(), target.path);
    const bool keep_alive = req_.keep_alive();
    const bool head = req_.method() == http::verb::head;
    switch (route.kind) {
      case RouteKind::kHealth:
        return send_reply(text_reply(http::status::ok, "ok"), keep_alive, head);
      case RouteKind::kMetrics:
        return send_reply(metrics_reply(ctx_->metrics, *ctx_->store), keep_alive, head);
      case RouteKind::kMethodNotAllowed: {
        HttpReply r = text_reply(http::status::method_not_allowed, "only GET, HEAD and OPTIONS");
        r.headers.emplace_back(http::field::allow, "GET, HEAD, OPTIONS");
        return send_reply(std::move(r), keep_alive, head);
      }
      case RouteKind::kPreflight:
        return send_reply(preflight_reply(), keep_alive, head);
      case RouteKind::kNotFound:
        return send_reply(text_reply(http::status::not_found, "not found", ErrorKind::kNotFound),
                          keep_alive, head);
      case RouteKind::kStream:
        return send_reply(text_reply(http::status::upgrade_required,
                                     "this is a WebSocket endpoint"), keep_alive, head);
      case RouteKind::kWebFile:
      case RouteKind::kRoot:
        // The viewer's files are public like any page (the models they fetch need the token).
        return send_reply(web_reply(route), keep_alive, head);
      default:
        break;
    }
    if (!is_authorized(req_, target.query, ctx_->options.token)) {
      return send_reply(unauthorized(), keep_alive, head);
    }
    if (route.kind == RouteKind::kModelList) {
      return send_reply(model_list_reply(*ctx_->store), keep_alive, head);
    }
    // Detail and file: the model may have to be built first, or rewritten for the format asked
    // for (the detail then describes, and the file is, what a stream of that format sends).
    const Result<std::optional<uint16_t>> format = parse_format_query(target.query);
    if (!format) {
      return send_reply(text_reply(http::status::bad_request, format.status().message(),
                                   ErrorKind::kBadRequest), keep_alive, head);
    }
    const std::string link_query =
        *format ? "?format=" + version_string(kPmVersionMajor, **format) : "";
    auto reply = [self = this->shared_from_this(), kind = route.kind, keep_alive, head,
                  link_query](Result<std::shared_ptr<const Model>> m) {
      net::post(self->executor_, [self, kind, keep_alive, head, link_query, m = std::move(m)]() mutable {
        if (self->stopping_) return;
        if (!m) return self->send_reply(model_error(m.status()), keep_alive, head);
        if (kind == RouteKind::kModelDetail) {
          return self->send_reply(model_detail_reply(**m, link_query), keep_alive, head);
        }
        self->send_reply(model_file_reply(std::move(*m), self->req_, !self->ctx_->options.token.empty()),
                         keep_alive, head);
      });
    };
    ctx_->store->acquire(route.id, format->value_or(kPmVersionMinor), std::move(reply));
  }

  HttpReply web_reply(const Route& route) const {
    const WebFiles* web = ctx_->web.get();
    if (web && route.kind == RouteKind::kRoot && web->find(kViewerPage)) {
      const std::string page = "/web/" + std::string(kViewerPage);
      HttpReply r = text_reply(http::status::found, "the viewer: " + page + "\n");
      r.headers.emplace_back(http::field::location, page);
      return r;
    }
    const WebFile* file = web && route.kind == RouteKind::kWebFile ? web->find(route.id) : nullptr;
    if (!file) return text_reply(http::status::not_found, "not found", ErrorKind::kNotFound);
    return web_file_reply(*file, req_);
  }

  static HttpReply unauthorized() {
    HttpReply r = text_reply(http::status::unauthorized, "missing or wrong token",
                             ErrorKind::kUnauthorized);
    r.headers.emplace_back(http::field::www_authenticate, "Bearer");
    return r;
  }

  // The page's origin, as the browser sent it ("" when the request names none).
  std::string_view origin() const {
    const auto it = req_.find(http::field::origin);
    return it == req_.end() ? std::string_view() : std::string_view(it->value().data(), it->value().size());
  }

  // A request that names an origin the server does not allow (origin_policy.h); none named
  // (a program, not a web page) is always allowed.
  bool origin_refused() const {
    const std::string_view o = origin();
    return !o.empty() && !origin_allowed(ctx_->options.allowed_origins, o);
  }

  HttpReply forbidden_origin() const {
    return text_reply(http::status::forbidden,
                      "origin " + std::string(origin()) + " is not allowed (--allow-origin)",
                      ErrorKind::kForbiddenOrigin);
  }

  // OPTIONS: what the path allows; for a browser's preflight also the CORS answer.
  HttpReply preflight_reply() const {
    if (origin_refused()) return forbidden_origin();
    HttpReply r;
    r.status = http::status::no_content;
    r.content_type.clear();
    r.headers.emplace_back(http::field::allow, "GET, HEAD, OPTIONS");
    r.preflight = true;
    return r;
  }

  static HttpReply model_error(const Status& st) {
    // Unknown ids and models that failed to build are both "not found" to a client.
    return text_reply(http::status::not_found, st.message(),
                      st.code() == StatusCode::kInvalidArgument ? ErrorKind::kNotFound
                                                                : ErrorKind::kModelUnavailable);
  }

  void handle_upgrade() {
    const RequestTarget target = split_target(std::string_view(req_.target().data(), req_.target().size()));
    const Route route = match_route(req_.method(), target.path);
    if (route.kind != RouteKind::kStream) {
      return send_reply(text_reply(http::status::not_found, "not a stream", ErrorKind::kNotFound),
                        false, false);
    }
    // Browsers let any page open a WebSocket anywhere (no CORS): the server checks the page.
    if (origin_refused()) return send_reply(forbidden_origin(), false, false);
    if (!is_authorized(req_, target.query, ctx_->options.token)) {
      return send_reply(unauthorized(), false, false);
    }
    Result<StreamQuery> query = parse_stream_query(target.query);
    if (!query) {
      return send_reply(text_reply(http::status::bad_request, query.status().message(),
                                   ErrorKind::kBadRequest), false, false);
    }
    // The stream's slot is taken before the model: a request that waits for a model being
    // loaded or built holds one, so the caps bound the waiting connections too.
    SessionRegistry::Refusal refusal = SessionRegistry::Refusal::kNone;
    auto slot = std::make_shared<StreamSlot>(ctx_->registry.reserve_stream(
        address_, ctx_->options.max_sessions, ctx_->options.max_sessions_per_ip, &refusal));
    if (!slot->held() || ctx_->stopping.load()) return send_reply(unavailable(refusal), false, false);
    // A model that is ready comes back at once, on this strand: dispatch goes on without a
    // trip through the io_context queue (behind every busy stream's write); one that is being
    // built comes back on the build thread and is posted.
    // A client that reads an older format than the model's gets the model rewritten for it.
    const uint16_t format_minor = query->format_minor;
    ctx_->store->acquire(route.id, format_minor, [self = this->shared_from_this(),
                                                  q = std::move(*query), slot](
                                                     Result<std::shared_ptr<const Model>> m) mutable {
      net::dispatch(self->executor_, [self, q = std::move(q), m = std::move(m), slot]() mutable {
        if (!self->stopping_) self->on_stream_model(std::move(q), std::move(m), std::move(*slot));
      });
    });
  }

  // 503: the server is shutting down, or a cap on streams at once refused a new one.
  HttpReply unavailable(SessionRegistry::Refusal refusal) const {
    HttpReply r = text_reply(http::status::service_unavailable,
                             ctx_->stopping.load() ? "server shutting down"
                             : refusal == SessionRegistry::Refusal::kPerAddress
                                 ? "too many sessions from your address"
                                 : "too many sessions",
                             ErrorKind::kTooManySessions);
    r.headers.emplace_back(http::field::retry_after, "1");
    return r;
  }

  void on_stream_model(StreamQuery query, Result<std::shared_ptr<const Model>> m, StreamSlot slot) {
    if (!m) return send_reply(model_error(m.status()), false, false);
    const std::shared_ptr<const Model>& model = *m;
    switch (check_resume(query, model->header.finest_checksum, model->header.batch_count)) {
      case ResumeRefusal::kNone:
        break;
      case ResumeRefusal::kChecksumMismatch:
        return send_reply(text_reply(http::status::conflict,
                                     "checksum does not match the model (it changed): start over",
                                     ErrorKind::kResumeConflict), false, false);
      case ResumeRefusal::kBeyondLastBatch:
        return send_reply(text_reply(http::status::range_not_satisfiable,
                                     "from_batch beyond the model's " +
                                         std::to_string(model->header.batch_count) + " batches",
                                     ErrorKind::kRangeNotSatisfiable), false, false);
    }
    if (ctx_->stopping.load()) return send_reply(unavailable(SessionRegistry::Refusal::kNone), false, false);
    upgraded_ = true;
    UpgradedStream request{model, std::move(query), std::move(slot), peer_, accepted_};
    if constexpr (kIsTls<Stream>) {
      start_ws_session(std::move(stream_), std::move(req_), std::move(request), ctx_);
    } else {
      start_ws_session(std::move(stream_.next_layer()), std::move(req_), std::move(request), ctx_);
    }
  }

  template <class Body>
  void finish_response(http::response<Body>& res, HttpReply& r, bool keep_alive, bool head,
                       uint64_t length) {
    res.set(http::field::server, "pmstream-server");
    if (!r.content_type.empty()) res.set(http::field::content_type, r.content_type);
    for (auto& [field, value] : r.headers) res.set(field, value);
    for (auto& [field, value] : cors_headers(ctx_->options.allowed_origins, origin(), r.preflight)) {
      res.set(field, value);
    }
    if (r.status != http::status::not_modified && r.status != http::status::no_content) {
      res.content_length(length);
    }
    res.keep_alive(keep_alive);
    (void)head;
  }

  void send_reply(HttpReply r, bool keep_alive, bool head) {
    if (r.error != ErrorKind::kCount) ctx_->metrics.count_error(r.error);
    const unsigned version = req_.version() ? req_.version() : 11;
    // Big bodies to slow readers: allow the time of a 16 KiB/s link on top of the timeout.
    const uint64_t length = r.slice ? r.slice_size : r.body.size();
    const auto timeout = ctx_->options.idle_timeout + std::chrono::seconds(length >> 14);
    beast::get_lowest_layer(stream_).expires_after(timeout);
    if (r.slice) {
      if constexpr (!kIsTls<Stream>) {
        if (r.model && ctx_->options.sendfile != SendfileMode::kOff && !head) {
          send_by_file(*r.model, timeout);
        }
      }
      using Response = http::response<http::span_body<const char>>;
      auto res = std::make_shared<Response>(r.status, version);
      res->body() = boost::beast::span<const char>(
          reinterpret_cast<const char*>(r.slice), head ? 0 : size_t(r.slice_size));
      finish_response(*res, r, keep_alive, head, r.slice_size);
      reply_model_ = std::move(r.model);  // the body points into it
      write(std::move(res));
    } else {
      using Response = http::response<http::string_body>;
      auto res = std::make_shared<Response>(r.status, version);
      const uint64_t size = r.body.size();
      if (!head) res->body() = std::move(r.body);
      finish_response(*res, r, keep_alive, head, size);
      write(std::move(res));
    }
  }

  template <class Response>
  void write(std::shared_ptr<Response> res) {
    const bool close = res->need_eof();
    Response& ref = *res;
    reply_ = std::move(res);
    http::async_write(stream_, ref,
                      beast::bind_front_handler(&HttpSession::on_write, this->shared_from_this(),
                                                close));
  }

  // The body goes by sendfile, whose waits for a writable socket the stream's own timeout does
  // not cover: a timer of the write's own closes the socket of a reader that stalls.
  void send_by_file(const Model& model, std::chrono::steady_clock::duration timeout) {
    stream_.set_file(&model.bytes);
    write_timer_.expires_after(timeout);
    // The generation tells a timer that fired as its write completed from the next write's.
    write_timer_.async_wait([weak = this->weak_from_this(), gen = ++write_gen_](beast::error_code ec) {
      auto self = weak.lock();
      if (ec || !self || self->write_gen_ != gen) return;
      self->ctx_->metrics.count_error(ErrorKind::kIdleTimeout);
      beast::get_lowest_layer(self->stream_).close();
    });
  }

  void on_write(bool close, beast::error_code ec, size_t) {
    if constexpr (!kIsTls<Stream>) stream_.set_file(nullptr);
    ++write_gen_;
    write_timer_.cancel();
    reply_.reset();
    reply_model_.reset();
    if (ec) return;
    if (close) return do_eof();
    do_read();
  }

  void do_eof() {
    if constexpr (kIsTls<Stream>) {
      beast::get_lowest_layer(stream_).expires_after(ctx_->options.handshake_timeout);
      stream_.async_shutdown(
          beast::bind_front_handler(&HttpSession::on_shutdown, this->shared_from_this()));
    } else {
      beast::error_code ec;
      beast::get_lowest_layer(stream_).socket().shutdown(tcp::socket::shutdown_send, ec);
    }
  }

  void on_shutdown(beast::error_code) {}

  Stream stream_;
  SessionExecutor executor_;
  SessionTimer write_timer_;  // send_by_file's
  uint64_t write_gen_ = 0;
  beast::flat_buffer buffer_;
  std::shared_ptr<ServerContext> ctx_;
  std::string peer_;     // address:port
  std::string address_;  // address only, for the per-address cap
  Clock::time_point accepted_;
  uint64_t registry_id_ = 0;
  std::optional<http::request_parser<http::string_body>> parser_;
  HttpRequest req_;
  std::shared_ptr<void> reply_;                // the response being written
  std::shared_ptr<const Model> reply_model_;  // what its body points into
  bool upgraded_ = false;
  bool stopping_ = false;
};

// Reads the first bytes to tell TLS from plain HTTP (only when the server has TLS).
class DetectSession : public std::enable_shared_from_this<DetectSession> {
 public:
  DetectSession(SessionSocket&& socket, const tcp::endpoint& ep, std::shared_ptr<ServerContext> ctx,
                Clock::time_point accepted)
      : stream_(std::move(socket)), ctx_(std::move(ctx)), accepted_(accepted) {
    address_ = ep.address().to_string();
    peer_ = ep.address().is_v6() ? "[" + address_ + "]:" + std::to_string(ep.port())
                                 : address_ + ":" + std::to_string(ep.port());
    beast::error_code ec;
    stream_.socket().set_option(tcp::no_delay(true), ec);
    if (ctx_->options.send_buffer != 0) {
      // Bounds what the kernel holds for a slow reader, on top of our one frame in flight.
      stream_.socket().set_option(net::socket_base::send_buffer_size(int(ctx_->options.send_buffer)), ec);
    }
  }

  void run() {
    if (!ctx_->tls) return start_plain();
    stream_.expires_after(ctx_->options.handshake_timeout);
    beast::async_detect_ssl(stream_, buffer_,
                            beast::bind_front_handler(&DetectSession::on_detect, shared_from_this()));
  }

 private:
  void on_detect(beast::error_code ec, bool tls) {
    if (ec) {
      if (ec == beast::error::timeout) ctx_->metrics.count_error(ErrorKind::kHandshakeTimeout);
      return;
    }
    if (!tls) return start_plain();
    std::make_shared<HttpSession<SslStream>>(std::move(stream_), std::move(buffer_), ctx_, peer_,
                                             address_, accepted_)
        ->run();
  }

  void start_plain() {
    std::make_shared<HttpSession<PlainStream>>(std::move(stream_), std::move(buffer_), ctx_,
                                                     peer_, address_, accepted_)
        ->run();
  }

  SessionStream stream_;
  beast::flat_buffer buffer_;
  std::shared_ptr<ServerContext> ctx_;
  Clock::time_point accepted_;
  std::string peer_;
  std::string address_;
};

}  // namespace

void start_connection(SessionSocket socket, const tcp::endpoint& peer,
                      std::shared_ptr<ServerContext> ctx, Clock::time_point accepted) {
  std::make_shared<DetectSession>(std::move(socket), peer, std::move(ctx), accepted)->run();
}

}  // namespace pm
