#include "client/net/fetch_args.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>

#include "client/cli/cli_common.h"
#include "client/net/byte_rate.h"

namespace pm::net {

const char* const kFetchUsage =
    "Usage: pmstream-client fetch URL [--faces N | --error E | --bytes B] [--rate R]\n"
    "                             [-o OUT.ply] [--snapshots 1,5,25,100] [--token T]\n"
    "                             [--format 1.M] [--json] [--quiet] [--insecure] [--ca FILE]\n"
    "\n"
    "Streams a progressive mesh from a pmstream server (URL like\n"
    "ws://127.0.0.1:8080/v1/stream/bunny, or wss:// for TLS), refining it as batches arrive,\n"
    "and resumes from the last complete batch if the connection drops. A URL that names a\n"
    ".pm file (http://127.0.0.1:8080/v1/models/bunny.pm, or any web server or CDN; https://\n"
    "for TLS) is downloaded by HTTP GET and refined in the same way as its bytes arrive; the\n"
    "limits are then the client's own, a dropped connection resumes with a Range request,\n"
    "redirects are followed (at most 5), and there is no --rate.\n"
    "\n"
    "  --faces N        ask the server to stop once N faces are reached, and write the finest\n"
    "                   LOD with at most N faces (as 'decode --faces N')\n"
    "  --error E        stop once the error estimate is at most E model units, and write the\n"
    "                   coarsest LOD with error <= E (as 'decode --error E')\n"
    "  --bytes B        receive at most about B bytes (suffixes k, M: 1000s), write what came\n"
    "  --rate R         ask the server to cap the stream at R bytes/s (suffixes k, M)\n"
    "  -o, --output OUT.ply|OUT.obj   write the LOD (the full mesh without a limit)\n"
    "  --snapshots P,.. also write OUT-Ppct.ply when P % of the full face count is reached\n"
    "  --token T        bearer token, if the server wants one\n"
    "  --format 1.M     ask for a stream in format 1.M or older, as a client of that version\n"
    "                   does (the server rewrites newer models); default: this client's\n"
    "  --json           print the summary as one JSON object\n"
    "  --quiet          no progress line and no summary (errors still go to stderr)\n"
    "  --insecure       wss, https: do not verify the server's certificate\n"
    "  --ca FILE        wss, https: trust the CA certificates in FILE instead of the system's\n"
    "  -h, --help       this text\n"
    "\n"
    "The full mesh is verified against the checksum in the stream header.\n"
    "Exit status: 0 success, 1 network, server or stream error, 2 usage error, 3 internal error.\n";

Result<std::vector<double>> parse_snapshot_list(const std::string& option, const std::string& text) {
  std::vector<double> out;
  size_t begin = 0;
  while (begin <= text.size()) {
    const size_t comma = std::min(text.find(',', begin), text.size());
    const std::string item = text.substr(begin, comma - begin);
    Result<double> v = cli::parse_non_negative(option, item);
    if (!v || *v <= 0 || *v > 100) {
      return Status::invalid_argument(option + " takes percents in (0, 100] separated by commas (got '" +
                                      item + "' in '" + text + "')");
    }
    out.push_back(*v);
    begin = comma + 1;
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

Result<uint16_t> parse_format_version(const std::string& option, const std::string& text) {
  const std::optional<uint16_t> minor = pm::parse_format_version(text);
  if (!minor || *minor > kPmVersionMinor) {
    return Status::invalid_argument(option + " takes a format version from " +
                                    version_string(kPmVersionMajor, 0) + " to " +
                                    version_string(kPmVersionMajor, kPmVersionMinor) + " (got '" +
                                    text + "')");
  }
  return *minor;
}

std::string snapshot_path(const std::string& output, double percent) {
  // The extension as written (file_extension lower-cases it).
  const size_t ext_size = cli::file_extension(output).size();
  const std::string stem = output.substr(0, output.size() - ext_size);
  const std::string ext = output.substr(output.size() - ext_size);
  char pct[32];
  std::snprintf(pct, sizeof(pct), "%g", percent);
  return stem + "-" + pct + "pct" + ext;
}

Result<FetchArgs> parse_fetch_args(const std::vector<std::string>& args) {
  FetchArgs out;
  cli::ArgCursor cur(args);
  std::string url_text;
  int limits = 0;
  while (cur.next()) {
    const std::string& name = cur.name();
    if (name == "-h" || name == "--help") {
      out.help = true;
      return out;
    }
    if (name == "--quiet" || name == "--json" || name == "--insecure") {
      PM_RETURN_IF_ERROR(cur.no_value());
      (name == "--quiet" ? out.quiet : name == "--json" ? out.json : out.insecure) = true;
      continue;
    }
    if (!cur.is_option()) {
      PM_RETURN_IF_ERROR(cur.take_url(&url_text));
      continue;
    }
    const bool known = name == "-o" || name == "--output" || name == "--faces" ||
                       name == "--error" || name == "--bytes" || name == "--rate" ||
                       name == "--snapshots" || name == "--token" || name == "--ca" ||
                       name == "--format";
    if (!known) return Status::invalid_argument("unknown option '" + name + "'");
    PM_ASSIGN_OR_RETURN(const std::string value, cur.value());
    if (name == "-o" || name == "--output") {
      out.output = value;
    } else if (name == "--faces") {
      PM_ASSIGN_OR_RETURN(const uint64_t n, cli::parse_count(name, value));
      out.request.max_faces = n;
      out.target.kind = cli::LodTarget::Kind::kMaxFaces;
      out.target.count = n;
      ++limits;
    } else if (name == "--error") {
      PM_ASSIGN_OR_RETURN(const double e, cli::parse_non_negative(name, value));
      out.request.max_error = e;
      out.target.kind = cli::LodTarget::Kind::kMaxError;
      out.target.error = e;
      ++limits;
    } else if (name == "--bytes") {
      PM_ASSIGN_OR_RETURN(const uint64_t b, parse_byte_rate(name, value));
      out.request.max_bytes = b;
      ++limits;
    } else if (name == "--rate") {
      PM_ASSIGN_OR_RETURN(out.request.rate, parse_byte_rate(name, value));
    } else if (name == "--snapshots") {
      PM_ASSIGN_OR_RETURN(out.snapshots, parse_snapshot_list(name, value));
    } else if (name == "--token") {
      out.request.token = value;
    } else if (name == "--format") {
      PM_ASSIGN_OR_RETURN(out.request.format_minor, parse_format_version(name, value));
    } else {
      out.ca_file = value;
    }
  }
  if (url_text.empty()) return Status::invalid_argument("no URL given (ws://HOST:PORT/v1/stream/MODEL)");
  if (limits > 1) return Status::invalid_argument("give at most one of --faces, --error and --bytes");
  if (!out.snapshots.empty() && out.output.empty()) {
    return Status::invalid_argument("--snapshots needs -o OUT.ply (snapshots are named OUT-Ppct.ply)");
  }
  if (!out.output.empty()) {
    const std::string ext = cli::file_extension(out.output);
    if (ext != ".ply" && ext != ".obj") {
      return Status::invalid_argument(out.output + ": output must end in .ply or .obj");
    }
  }
  PM_ASSIGN_OR_RETURN(out.request.url, parse_stream_url(url_text));
  return out;
}

}  // namespace pm::net
