// What every session of one server shares: options, models, metrics, the session registry and
// the TLS context. Sessions hold it by shared_ptr, so it outlives the last of them.
#pragma once

#include <atomic>
#include <boost/asio/ssl/context.hpp>
#include <memory>

#include "server/net/metrics.h"
#include "server/net/model_store.h"
#include "server/net/server_args.h"
#include "server/net/session_registry.h"
#include "server/net/web_files.h"

namespace pm {

struct ServerContext {
  ServerOptions options;
  std::shared_ptr<ModelStore> store;
  Metrics metrics;
  SessionRegistry registry;
  std::unique_ptr<boost::asio::ssl::context> tls;  // null: plain HTTP and ws only
  std::unique_ptr<const WebFiles> web;             // null: no --web
  std::atomic<bool> stopping{false};
};

}  // namespace pm
