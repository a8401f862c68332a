#include "client/net/load_args.h"

#include "client/cli/cli_common.h"
#include "client/net/byte_rate.h"
#include "client/net/fetch_args.h"
#include "client/net/http_fetch.h"

namespace pm::net {

const char* const kLoadUsage =
    "Usage: pmstream-client load URL --clients N [--duration S | --streams M] [--ramp S]\n"
    "                            [--rate R] [--drop P] [--discard] [--reuse-connection]\n"
    "                            [--threads T] [--json]\n"
    "                            [--token T] [--format 1.M] [--seed X] [--insecure]\n"
    "                            [--ca FILE]\n"
    "\n"
    "Load test: N concurrent sessions on one event loop stream the model at URL. A URL that\n"
    "names a .pm file (http://HOST:PORT/v1/models/MODEL.pm, or the file on any web server or\n"
    "CDN) is downloaded by HTTP GET instead, each download decoded and verified as a stream.\n"
    "\n"
    "  --clients N    concurrent sessions (required)\n"
    "  --duration S   each session streams again and again until S seconds have passed\n"
    "  --streams M    M streams in all (default: one per session)\n"
    "  --ramp S       spread the session starts over S seconds\n"
    "  --rate R       ask the server to cap each stream at R bytes/s (suffixes k, M)\n"
    "  --drop P       with probability P per stream, close the connection at a random byte\n"
    "                 and resume on a new one (from_batch; a .pm file: a Range request)\n"
    "  --discard      only receive the bytes (no decoding, no checksum)\n"
    "  --reuse-connection\n"
    "                 run each session's streams one after another on one WebSocket\n"
    "                 (keep_open=1 and a stream message after each end) instead of a new\n"
    "                 connection per stream (a .pm file: HTTP keep-alive)\n"
    "  --threads T    event loop threads (default 2)\n"
    "  --json         print the report as one JSON object\n"
    "  --token T      bearer token, if the server wants one\n"
    "  --format 1.M   ask for streams in format 1.M or older, as clients of that version do\n"
    "  --seed X       seed of the drop choices (default 1)\n"
    "  --insecure     wss, https: do not verify the server's certificate\n"
    "  --ca FILE      wss, https: trust the CA certificates in FILE\n"
    "  -h, --help     this text\n"
    "\n"
    "Reports sessions ok and failed, time to first byte, base mesh and full mesh (p50, p90,\n"
    "p99, max), throughput, errors by kind and the client's own CPU time.\n"
    "Exit status: 0 every stream ok, 1 some stream failed, 2 usage error, 3 internal error.\n";

Result<LoadArgs> parse_load_args(const std::vector<std::string>& args) {
  LoadArgs out;
  cli::ArgCursor cur(args);
  std::string url_text;
  bool have_clients = false, have_streams = false;
  while (cur.next()) {
    const std::string& name = cur.name();
    if (name == "-h" || name == "--help") {
      out.help = true;
      return out;
    }
    if (name == "--discard" || name == "--json" || name == "--insecure" ||
        name == "--reuse-connection") {
      PM_RETURN_IF_ERROR(cur.no_value());
      (name == "--discard"            ? out.discard
       : name == "--json"             ? out.json
       : name == "--reuse-connection" ? out.reuse_connection
                                      : out.insecure) = true;
      continue;
    }
    if (!cur.is_option()) {
      PM_RETURN_IF_ERROR(cur.take_url(&url_text));
      continue;
    }
    const bool known = name == "--clients" || name == "--duration" || name == "--streams" ||
                       name == "--ramp" || name == "--rate" || name == "--drop" ||
                       name == "--threads" || name == "--token" || name == "--seed" ||
                       name == "--ca" || name == "--format";
    if (!known) return Status::invalid_argument("unknown option '" + name + "'");
    PM_ASSIGN_OR_RETURN(const std::string value, cur.value());
    if (name == "--clients" || name == "--threads") {
      PM_ASSIGN_OR_RETURN(const uint64_t n, cli::parse_count(name, value));
      if (n == 0 || n > 1000000) {
        return Status::invalid_argument(name + " must be in 1..1000000 (got '" + value + "')");
      }
      (name == "--clients" ? out.clients : out.threads) = uint32_t(n);
      have_clients |= name == "--clients";
    } else if (name == "--streams") {
      PM_ASSIGN_OR_RETURN(out.streams, cli::parse_count(name, value));
      if (out.streams == 0) return Status::invalid_argument("--streams must be at least 1");
      have_streams = true;
    } else if (name == "--duration" || name == "--ramp") {
      PM_ASSIGN_OR_RETURN(const double s, cli::parse_non_negative(name, value));
      (name == "--duration" ? out.duration : out.ramp) = s;
      if (name == "--duration" && s <= 0) return Status::invalid_argument("--duration must be > 0");
    } else if (name == "--drop") {
      PM_ASSIGN_OR_RETURN(out.drop, cli::parse_non_negative(name, value));
      if (out.drop > 1) {
        return Status::invalid_argument("--drop is a probability in [0, 1] (got '" + value + "')");
      }
    } else if (name == "--rate") {
      PM_ASSIGN_OR_RETURN(out.request.rate, parse_byte_rate(name, value));
    } else if (name == "--seed") {
      PM_ASSIGN_OR_RETURN(out.seed, cli::parse_count(name, value));
    } else if (name == "--token") {
      out.request.token = value;
    } else if (name == "--format") {
      PM_ASSIGN_OR_RETURN(out.request.format_minor, parse_format_version(name, value));
    } else {
      out.ca_file = value;
    }
  }
  if (url_text.empty()) return Status::invalid_argument("no URL given (ws://HOST:PORT/v1/stream/MODEL)");
  if (!have_clients) return Status::invalid_argument("--clients N is required");
  if (have_streams && out.duration > 0) {
    return Status::invalid_argument("give --duration or --streams, not both");
  }
  if (!have_streams && out.duration == 0) out.streams = out.clients;
  PM_ASSIGN_OR_RETURN(out.request.url, parse_stream_url(url_text));
  if (is_file_url(out.request.url) && out.request.rate > 0) {
    return Status::invalid_argument("--rate needs a stream URL (ws://HOST/v1/stream/MODEL): '" + url_text +
                                    "' names a .pm file, downloaded by HTTP GET, which the server does not pace");
  }
  return out;
}

}  // namespace pm::net
