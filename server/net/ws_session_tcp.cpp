// start_ws_session over plain TCP (the zero-copy stream of zero_copy_stream.h).
#include "server/net/ws_session_impl.h"

namespace pm {

using namespace ws_detail;

void start_ws_session(SessionStream stream, HttpRequest req, UpgradedStream request,
                      std::shared_ptr<ServerContext> ctx) {
  // The session holds the model, so the model's bytes outlive the stream.
  const SendfileMode mode = ctx->options.sendfile;
  const ModelBytes* file = mode == SendfileMode::kOff ? nullptr : &request.model->bytes;
  const int64_t min_streams = mode == SendfileMode::kAuto ? ctx->options.sendfile_sessions : 0;
  ZeroCopyTcpStream next(std::move(stream), file, ctx->metrics, min_streams);
  std::make_shared<WsSession<ZeroCopyTcpStream>>(std::move(next),
                                                 std::move(req), std::move(request),
                                                 std::move(ctx))
      ->run();
}

}  // namespace pm
