#include "client/net/http_fetch.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <type_traits>
#include <vector>

#include <boost/asio/dispatch.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>

#include "client/net/connect.h"
#include "client/net/payload_sink.h"
#include "proto/pm_format.h"

namespace pm::net {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace ssl = asio::ssl;
using tcp = asio::ip::tcp;
using Clock = std::chrono::steady_clock;

// Body bytes a read hands to the receiver at most: a few chunks of a small model, so that the
// mesh refines in steps even over loopback.
constexpr size_t kReadBytes = 64 * 1024;

// Redirects followed at most, as browsers and curl do (RFC 9110 15.4 leaves it to the client).
constexpr uint32_t kMaxRedirects = 5;

bool is_redirect(int status) {
  return status == 301 || status == 302 || status == 303 || status == 307 || status == 308;
}

// What a download carries over to the one that follows a redirect.
struct Carried {
  std::chrono::steady_clock::time_point t0;
  uint32_t redirects = 0;
  uint32_t connections = 0;
  std::string model;  // the first URL's
};

void start_download(asio::io_context& ioc, ssl::context* tls, const StreamRequest& request,
                    const SessionOptions& options, StreamObserver* observer, StreamDone done,
                    const std::optional<Carried>& carried);

const char* status_meaning(int status) {
  switch (status) {
    case 401: return "missing or wrong token (give --token)";
    case 403: return "forbidden";
    case 404: return "no such file";
    case 416: return "range not satisfiable";
    default: return "not a .pm file";
  }
}

template <bool kTls>
class HttpFetch : public std::enable_shared_from_this<HttpFetch<kTls>> {
  using Tcp = beast::tcp_stream;
  using Stream = std::conditional_t<kTls, beast::ssl_stream<Tcp>, Tcp>;

 public:
  HttpFetch(asio::io_context& ioc, ssl::context* tls, const StreamRequest& request,
            const SessionOptions& options, StreamObserver* observer, StreamDone done,
            const std::optional<Carried>& carried)
      : ioc_(ioc),
        strand_(asio::make_strand(ioc)),
        tls_(tls),
        request_(request),
        options_(options),
        observer_(observer),
        done_(std::move(done)),
        resolver_(strand_),
        timer_(strand_),
        sink_(options.decode, options.keep_vsplits),
        body_(options.decode ? kReadBytes : std::max<size_t>(options.discard_read_bytes, 4096)),
        rng_(options.seed) {
    if (carried) {
      t0_ = carried->t0;
      redirects_ = carried->redirects;
      result_.connections = carried->connections;
      model_ = carried->model;
    } else {
      t0_ = Clock::now();
      model_ = request.url.model;
      if (is_file_url(request.url)) model_.resize(model_.size() - 3);  // less ".pm"
    }
    result_.redirects = redirects_;
  }

  void start() {
    asio::dispatch(strand_, beast::bind_front_handler(&HttpFetch::do_connect, this->shared_from_this()));
  }

 private:
  double since_start() const { return std::chrono::duration<double>(Clock::now() - t0_).count(); }
  Tcp& tcp_layer() { return beast::get_lowest_layer(*stream_); }

  void do_connect() {
    ++result_.connections;
    connection_start_ = result_.bytes;
    parser_.reset();
    buffer_.clear();
    result_.hello.model = model_;
    if constexpr (kTls) {
      stream_.emplace(strand_, *tls_);
    } else {
      stream_.emplace(strand_);
    }
    // The connection and the TLS handshake (do_request gives the request and the response
    // header their own, longer, time).
    tcp_layer().expires_after(options_.handshake_timeout);
    async_connect_to(request_.url, resolver_, tcp_layer(),
                     [self = this->shared_from_this()](beast::error_code ec, bool resolved) {
                       if (!resolved) {
                         return self->fail("resolve", "cannot resolve host '" + self->request_.url.host +
                                                          "': " + ec.message());
                       }
                       self->on_connect(ec);
                     });
  }

  void on_connect(beast::error_code ec) {
    if (ec) return lost(kind_of(ec, "connect"), "cannot connect to " + request_.url.host_header + ": " + ec.message());
    if constexpr (kTls) {
      if (!prepare_tls_client(*stream_, request_.url.host)) return fail("tls", "cannot set the TLS server name");
      stream_->async_handshake(ssl::stream_base::client, [self = this->shared_from_this()](beast::error_code e) {
        if (e) return self->fail("tls", "TLS handshake with " + self->request_.url.host_header + " failed: " + e.message());
        self->do_request();
      });
    } else {
      do_request();
    }
  }

  void do_request() {
    tcp_layer().expires_after(options_.response_timeout);  // the request and the response header
    // format=1.M as on a stream: pmstream-server then sends nothing newer (6.1); other servers
    // ignore it.
    request_line_ = {http::verb::get,
                     request_target(request_.url, "format=" + version_string(kPmVersionMajor, request_.format_minor)),
                     11};
    request_line_.set(http::field::host, request_.url.host_header);
    request_line_.set(http::field::user_agent, "pmstream-client");
    request_line_.set(http::field::accept_encoding, "identity");
    if (!request_.token.empty()) request_line_.set(http::field::authorization, "Bearer " + request_.token);
    // The first max_bytes bytes only (a server that ignores the range is cut short below); a
    // resume asks for the rest of the same file (If-Range: else the server sends it all, 200).
    const uint64_t from = result_.bytes;
    if (request_.max_bytes || from > 0) {
      const std::string last = request_.max_bytes ? std::to_string(std::max<uint64_t>(*request_.max_bytes, 1) - 1) : "";
      request_line_.set(http::field::range, "bytes=" + std::to_string(from) + "-" + last);
    }
    if (from > 0) request_line_.set(http::field::if_range, etag_);
    http::async_write(*stream_, request_line_, [self = this->shared_from_this()](beast::error_code ec, size_t) {
      if (ec) return self->lost(kind_of(ec, "dropped"), "sending the request failed: " + ec.message());
      self->parser_.emplace();
      self->parser_->body_limit(std::numeric_limits<uint64_t>::max());  // the decoder bounds chunks
      http::async_read_header(*self->stream_, self->buffer_, *self->parser_,
                              beast::bind_front_handler(&HttpFetch::on_header, self));
    });
  }

  void on_header(beast::error_code ec, size_t) {
    if (ec) return lost(kind_of(ec, "dropped"), "no HTTP response from " + request_.url.host_header + ": " + ec.message());
    const auto& response = parser_->get();
    const int status = response.result_int();
    const uint64_t from = result_.bytes;
    if (from > 0) {
      // A resume: the rest of the same file, from the byte asked for.
      const std::string expected = "bytes " + std::to_string(from) + "-";
      const auto range = response.find(http::field::content_range);
      if (status == 200) {
        // The whole file again: the same one from a server that ignores ranges (its bytes
        // before `from` are skipped), or another one.
        const auto etag = response.find(http::field::etag);
        if (etag == response.end() || std::string_view(etag->value().data(), etag->value().size()) != etag_) {
          return fail("changed", "GET " + request_.url.path + ": the file changed on the server after " +
                                     std::to_string(from) + " bytes (its ETag is no longer " + etag_ + "): start over");
        }
        skip_ = from;
        return read_body();
      }
      if (status != 206 || range == response.end() ||
          std::string_view(range->value().data(), range->value().size()).substr(0, expected.size()) != expected) {
        return fail("protocol", "GET " + request_.url.path + " from byte " + std::to_string(from) +
                                    ": HTTP " + std::to_string(status) + " without the range asked for");
      }
      return read_body();
    }
    if (is_redirect(status)) return follow_redirect(status);
    result_.t_hello = since_start();
    if (status != 200 && !(status == 206 && request_.max_bytes)) {
      result_.http_status = status;
      return fail("http_" + std::to_string(status),
                  "GET " + request_.url.path + ": HTTP " + std::to_string(status) + " (" +
                      status_meaning(status) + ")");
    }
    // The request asks for identity; a server that compresses anyway sends bytes that are
    // not the file.
    const auto coding = response.find(http::field::content_encoding);
    if (coding != response.end() && !beast::iequals(coding->value(), "identity")) {
      return fail("protocol", "GET " + request_.url.path + ": the response has Content-Encoding " +
                                  std::string(coding->value().data(), coding->value().size()) +
                                  " (asked for identity); a .pm file is already compressed");
    }
    const auto etag = response.find(http::field::etag);
    if (etag != response.end()) etag_ = std::string(etag->value().data(), etag->value().size());
    if (parser_->content_length()) result_.hello.bytes = *parser_->content_length();
    // A forced drop (load --drop) at a random byte of the body, resumed like a real one.
    if (options_.drop_probability > 0 && result_.hello.bytes > 1 &&
        std::uniform_real_distribution<double>(0, 1)(rng_) < options_.drop_probability) {
      drop_at_ = std::uniform_int_distribution<uint64_t>(1, result_.hello.bytes - 1)(rng_);
    }
    if (observer_) observer_->on_hello(result_.hello);
    read_body();
  }

  // The first response sent the file elsewhere: a new download of the Location, on a new
  // connection (a CDN's node, https), keeping this one's start and counts. The token goes only
  // to the same origin, as browsers and curl send credentials.
  void follow_redirect(int status) {
    const auto& response = parser_->get();
    const std::string what = "GET " + request_.url.path + ": HTTP " + std::to_string(status);
    const auto location = response.find(http::field::location);
    if (location == response.end()) return fail("redirect", what + " without a Location");
    const std::string target(location->value().data(), location->value().size());
    if (redirects_ >= kMaxRedirects) {
      return fail("redirect", what + " to " + target + ": more than " + std::to_string(kMaxRedirects) +
                                  " redirects");
    }
    Result<StreamUrl> next = resolve_redirect(request_.url, target);
    if (!next) return fail("redirect", what + " to an unusable Location: " + next.status().message());
    if (next->tls && tls_ == nullptr) return fail("redirect", what + " to " + target + ", an https URL, without TLS set up");
    StreamRequest request = request_;
    request.url = *next;
    if (next->tls != request_.url.tls || next->host_header != request_.url.host_header) request.token.clear();
    finished_ = true;  // this download hands over: its done_ goes to the next one
    close();
    start_download(ioc_, tls_, request, options_, observer_, std::move(done_),
                   Carried{t0_, redirects_ + 1, result_.connections, model_});
  }

  // The body. With a Content-Length (what file servers and CDNs send), straight from the
  // stream into body_, as many bytes as a read brings: Beast's parser reads at most what its
  // buffer has room for (the header's size, about 512 bytes a read here), a cost per read that
  // made `load --discard` 12x slower than wrk. Otherwise (chunked), through the parser.
  void read_body() {
    const auto length = parser_->content_length();
    raw_body_ = length && !parser_->chunked();
    if (!raw_body_) return read_parsed_body();
    raw_left_ = *length;
    // Body bytes read with the header: out of buffer_ before they are fed, since the feed may
    // end this download and start the next one on the connection, which reads into buffer_.
    size_t held = size_t(std::min<uint64_t>(buffer_.size(), raw_left_));
    while (held > 0) {
      const size_t n = std::min(held, body_.size());
      std::memcpy(body_.data(), buffer_.data().data(), n);
      buffer_.consume(n);
      held -= n;
      raw_left_ -= n;
      if (!take(body_.data(), n)) return;
    }
    if (finished_) return;
    read_raw_body();
  }

  void read_raw_body() {
    if (raw_left_ == 0) return body_done();
    tcp_layer().expires_after(options_.idle_timeout);
    const size_t want = size_t(std::min<uint64_t>(body_.size(), raw_left_));
    stream_->async_read_some(asio::buffer(body_.data(), want),
                             beast::bind_front_handler(&HttpFetch::on_raw_body, this->shared_from_this()));
  }

  void on_raw_body(beast::error_code ec, size_t n) {
    raw_left_ -= std::min<uint64_t>(n, raw_left_);
    if (n > 0 && !take(body_.data(), n)) return;
    if (finished_) return;
    if (ec) {
      return lost(kind_of(ec, "dropped"), "the download of " + request_.url.path + " stopped after " +
                                              std::to_string(result_.bytes) + " bytes: " + ec.message());
    }
    read_raw_body();
  }

  void read_parsed_body() {
    tcp_layer().expires_after(options_.idle_timeout);
    parser_->get().body().data = body_.data();
    parser_->get().body().size = body_.size();
    http::async_read_some(*stream_, buffer_, *parser_,
                          beast::bind_front_handler(&HttpFetch::on_body, this->shared_from_this()));
  }

  void on_body(beast::error_code ec, size_t) {
    if (ec == http::error::need_buffer) ec = {};  // the body buffer is full: hand it on
    const size_t n = body_.size() - parser_->get().body().size;
    if (n > 0 && !take(body_.data(), n)) return;
    if (finished_) return;
    if (ec) {
      return lost(kind_of(ec, "dropped"), "the download of " + request_.url.path + " stopped after " +
                                              std::to_string(result_.bytes) + " bytes: " + ec.message());
    }
    if (!parser_->is_done()) return read_parsed_body();
    body_done();
  }

  // Every byte of the response body read.
  void body_done() {
    if (sink_.complete()) return finish("complete");
    if (request_.max_bytes) return finish("limit");  // the range asked for
    fail("truncated", "the file " + request_.url.path + " ended after " + std::to_string(sink_.batches()) +
                          " batches, without its DONE chunk");
  }

  // Feeds n body bytes; false once the download is over (finished or failed).
  bool take(const uint8_t* data, size_t n) {
    const size_t skipped = size_t(std::min<uint64_t>(skip_, n));
    skip_ -= skipped;
    data += skipped;
    n -= skipped;
    if (n == 0) return true;
    if (request_.max_bytes) n = size_t(std::min<uint64_t>(n, *request_.max_bytes - result_.bytes));
    const bool drop = drop_at_ && result_.bytes + n >= *drop_at_;
    if (drop) n = size_t(*drop_at_ - result_.bytes);
    if (result_.t_first_byte < 0) result_.t_first_byte = since_start();
    // With a face or error limit, a chunk at a time: a read can bring many batches, and the
    // download stops after the first one that meets the limit.
    const StreamReceiver* rx = sink_.receiver();
    const bool by_chunk = rx && (request_.max_faces || request_.max_error);
    while (n > 0) {
      const size_t piece = by_chunk ? rx->chunk_bytes_in(data, n) : n;
      if (!feed(data, piece)) return false;
      data += piece;
      n -= piece;
    }
    if (drop) {
      drop_at_.reset();
      ++result_.forced_drops;
      lost("dropped", "forced drop");
      return false;
    }
    return true;
  }

  // Feeds one slice to the sink; false once the download is over (finished or failed).
  bool feed(const uint8_t* data, size_t n) {
    result_.bytes += n;
    const StreamReceiver* rx = sink_.receiver();
    const bool had_header = rx && rx->header();
    std::string kind;
    Result<PayloadEffect> fed = sink_.feed(data, n, &kind);
    if (!fed) {
      fail(kind, "file " + request_.url.path + ": " + fed.status().message());
      return false;
    }
    if (!had_header && rx && rx->header()) {
      const PmHeader& h = *rx->header();
      result_.hello.version = version_string(h.version_major, h.version_minor);
      result_.hello.batches = h.batch_count;
      result_.hello.finest_checksum = h.finest_checksum;
    }
    if (fed->base && result_.t_base < 0) result_.t_base = since_start();
    if (observer_) observer_->on_payload(rx, *fed, result_.bytes);
    if (sink_.complete()) {
      finish("complete");
      return false;
    }
    if (limit_reached()) {
      finish("limit");
      return false;
    }
    return true;
  }

  // As the server stops a stream (PROTOCOL.md 6.1): after the first batch that meets a limit,
  // never before batch 1; max_bytes at the byte.
  bool limit_reached() const {
    if (request_.max_bytes && result_.bytes >= *request_.max_bytes) return true;
    const StreamReceiver* rx = sink_.receiver();
    if (!rx || !rx->has_base() || rx->batches() == 0) return false;
    if (request_.max_faces && rx->lod().face_count() >= *request_.max_faces) return true;
    return request_.max_error && rx->error_model() <= *request_.max_error;
  }

  // A connection that ended before the file did: ask a new one for the rest (Range and
  // If-Range with the file's ETag; the decoder keeps its state, so any byte is a place to go
  // on from), or give up after max_reconnects tries in a row that bring nothing.
  void lost(const std::string& kind, const std::string& message) {
    if (finished_) return;
    if (result_.bytes > connection_start_) reconnects_in_row_ = 0;
    close();
    if (result_.bytes == 0 || etag_.empty()) {
      // Nothing to continue (or no validator to continue the same file with).
      if (result_.bytes == 0 && reconnects_in_row_ < options_.max_reconnects && kind != "connect" &&
          kind != "resolve") {
        ++reconnects_in_row_;
        return reconnect();
      }
      return fail(kind, message + (result_.bytes > 0 ? " (no ETag to resume the same file with)" : ""));
    }
    if (++reconnects_in_row_ > options_.max_reconnects) {
      return fail(kind, message + " (gave up after " + std::to_string(options_.max_reconnects) +
                            " reconnections without progress)");
    }
    ++result_.resumes;
    reconnect();
  }

  void reconnect() {
    timer_.expires_after(std::chrono::milliseconds(50 * reconnects_in_row_));
    timer_.async_wait([self = this->shared_from_this()](beast::error_code) {
      self->stream_.reset();
      self->do_connect();
    });
  }

  static std::string kind_of(const beast::error_code& ec, const char* otherwise) {
    return ec == beast::error::timeout ? "timeout" : otherwise;
  }

  void finish(const char* reason) {
    if (finished_) return;
    if (!sink_.has_base()) {
      return fail("limit", "the first " + std::to_string(result_.bytes) + " bytes of " + request_.url.path +
                               " hold no complete base mesh");
    }
    finished_ = true;
    result_.end_reason = reason;
    result_.complete = sink_.complete();
    result_.t_end = since_start();
    sink_.fill_counts(&result_);
    // Every byte of the response read and the connection kept alive: it can carry the next
    // download (load --reuse-connection), as a browser or wrk reuses connections.
    // (The DONE chunk ends the file: take() finishes on the body's last bytes, before
    // body_done().)
    const bool whole = raw_body_ ? raw_left_ == 0 : parser_->is_done();
    result_.reusable = options_.again && whole && parser_->keep_alive();
    if (!result_.reusable) close();
    done_(result_, sink_.receiver());
    if (result_.reusable) again();
  }

  // The next download on the same connection, if the caller wants one; else the close.
  void again() {
    if (!options_.again()) return close();
    t0_ = Clock::now();
    result_ = StreamResult();
    result_.hello.model = model_;
    sink_.reset();
    etag_.clear();
    connection_start_ = 0;
    reconnects_in_row_ = 0;
    skip_ = 0;
    drop_at_.reset();
    finished_ = false;
    raw_body_ = false;
    raw_left_ = 0;
    do_request();
  }

  void fail(const std::string& kind, const std::string& message) {
    if (finished_) return;
    finished_ = true;
    set_failure(&result_, kind, message);
    sink_.fill_counts(&result_);
    close();
    done_(result_, sink_.receiver());
  }

  void close() {
    if (!stream_) return;
    beast::error_code ignored;
    tcp_layer().socket().close(ignored);
  }

  asio::io_context& ioc_;
  asio::strand<asio::io_context::executor_type> strand_;
  ssl::context* tls_;
  const StreamRequest request_;
  const SessionOptions options_;
  StreamObserver* observer_;
  StreamDone done_;
  tcp::resolver resolver_;
  asio::steady_timer timer_;
  std::optional<Stream> stream_;
  http::request<http::empty_body> request_line_;
  beast::flat_buffer buffer_;
  std::optional<http::response_parser<http::buffer_body>> parser_;
  PayloadSink sink_;
  std::vector<uint8_t> body_;
  StreamResult result_;
  Clock::time_point t0_;
  std::string etag_;              // of the first response: a resume must get the same file
  uint64_t connection_start_ = 0;  // result_.bytes when this connection opened
  uint32_t reconnects_in_row_ = 0;
  uint64_t skip_ = 0;  // body bytes of this response already fed (a resume the server sent whole)
  std::mt19937_64 rng_;
  std::optional<uint64_t> drop_at_;  // a forced drop once this many body bytes are fed
  std::string model_;         // the first URL's file name, less ".pm" (hello.model)
  uint32_t redirects_ = 0;    // followed before this download
  bool finished_ = false;
  bool raw_body_ = false;       // this response's body is read by read_raw_body
  uint64_t raw_left_ = 0;       // body bytes still to read (read_raw_body)
};

void start_download(asio::io_context& ioc, ssl::context* tls, const StreamRequest& request,
                    const SessionOptions& options, StreamObserver* observer, StreamDone done,
                    const std::optional<Carried>& carried) {
  if (request.url.tls) {
    std::make_shared<HttpFetch<true>>(ioc, tls, request, options, observer, std::move(done), carried)->start();
  } else {
    std::make_shared<HttpFetch<false>>(ioc, tls, request, options, observer, std::move(done), carried)->start();
  }
}

}  // namespace

bool is_file_url(const StreamUrl& url) {
  constexpr std::string_view kExt = ".pm";
  return url.path.size() > kExt.size() && url.path.compare(url.path.size() - kExt.size(), kExt.size(), kExt) == 0;
}

void start_http_fetch(asio::io_context& ioc, ssl::context* tls, const StreamRequest& request,
                      const SessionOptions& options, StreamObserver* observer, StreamDone done) {
  start_download(ioc, tls, request, options, observer, std::move(done), std::nullopt);
}

}  // namespace pm::net
