// Fetching a .pm file by plain HTTP(S) GET instead of a WebSocket stream: the file route of
// pmstream-server (PROTOCOL.md 6.6, /v1/models/{id}.pm) or any web server or CDN that serves
// the files. The body goes to a StreamReceiver as it arrives, so the mesh refines as over a
// stream and a partial download is a partial stream (PROTOCOL.md 2.4). The request's limits
// are applied by the client: the read stops at the first batch that meets max_faces or
// max_error (as the server stops a stream), and max_bytes asks for the first bytes only
// (Range). A dropped connection resumes at the next byte on a new one (Range and If-Range
// with the file's ETag; from a server that ignores ranges, the same file again, its first
// bytes skipped; a file that changed meanwhile is an error, "changed"); options.drop_probability
// forces one such drop at a random byte, as on a stream. There is no rate cap. Redirects of
// the first response (301, 302, 303, 307, 308) are followed, at most 5, on new connections;
// the token goes only to the URL's own origin. Without options.decode the body only goes
// through a ChunkCounter (load --discard). With options.again, a connection that the server
// keeps alive after a whole response carries the next download (load --reuse-connection).
#pragma once

#include <boost/asio/io_context.hpp>
#include <boost/asio/ssl/context.hpp>

#include "client/net/stream_session.h"
#include "client/net/url.h"

namespace pm::net {

// True for a URL whose path names a .pm file (it ends in ".pm"): `fetch` gets it by GET.
bool is_file_url(const StreamUrl& url);

// Starts one download on `ioc` (request.rate must be 0). `tls` must be set for an https://
// URL and outlive the download (null: a redirect to https fails); the observer (may be null)
// too. `done` is called once per download with the result and the receiver (null without
// decode; valid only during the call). The result's hello is filled from the response and the file's HEAD: model, version, bytes (the
// Content-Length) and batches; t_hello is when the response header arrived.
void start_http_fetch(boost::asio::io_context& ioc, boost::asio::ssl::context* tls,
                      const StreamRequest& request, const SessionOptions& options,
                      StreamObserver* observer, StreamDone done);

}  // namespace pm::net
