#include "client/net/fetch_args.h"

#include <gtest/gtest.h>

#include "client/net/http_fetch.h"
#include "client/net/load_args.h"
#include "client/net/stream_session.h"

namespace pm::net {
namespace {

const char* kUrl = "ws://127.0.0.1:8080/v1/stream/bunny";

TEST(LoadSessionsTest, DiscardReadsAreLargeForFewSessionsAndShare32MBAmongMany) {
  EXPECT_EQ(discard_read_bytes_for(0), 256u * 1024);
  EXPECT_EQ(discard_read_bytes_for(1), 256u * 1024);
  EXPECT_EQ(discard_read_bytes_for(128), 256u * 1024);
  EXPECT_EQ(discard_read_bytes_for(256), 128u * 1024);
  EXPECT_EQ(discard_read_bytes_for(300), 108u * 1024);  // whole pages of 32 MB / 300
  EXPECT_EQ(discard_read_bytes_for(1000), 64u * 1024);
  EXPECT_EQ(discard_read_bytes_for(100000), 64u * 1024);
}

TEST(FetchArgsTest, ParsesEveryOption) {
  Result<FetchArgs> a = parse_fetch_args({kUrl, "--faces", "500", "--rate=64k", "-o", "out/b.ply",
                                          "--snapshots", "25,1,5,5", "--token", "sesame",
                                          "--quiet", "--json"});
  ASSERT_TRUE(a) << a.status().message();
  EXPECT_EQ(a->request.url.model, "bunny");
  EXPECT_EQ(a->request.max_faces, 500u);
  EXPECT_EQ(a->target.kind, cli::LodTarget::Kind::kMaxFaces);
  EXPECT_EQ(a->target.count, 500u);
  EXPECT_EQ(a->request.rate, 64000u);
  EXPECT_EQ(a->request.token, "sesame");
  EXPECT_EQ(a->output, "out/b.ply");
  EXPECT_EQ(a->snapshots, (std::vector<double>{1, 5, 25}));
  EXPECT_TRUE(a->quiet);
  EXPECT_TRUE(a->json);
  EXPECT_FALSE(a->request.max_error);
  EXPECT_EQ(a->request.format_minor, kPmVersionMinor);  // this client's format by default
}

TEST(FetchArgsTest, FormatIsAVersionThisClientDecodes) {
  Result<FetchArgs> a = parse_fetch_args({kUrl, "--format", "1.3"});
  ASSERT_TRUE(a) << a.status().message();
  EXPECT_EQ(a->request.format_minor, 3u);
  Result<LoadArgs> l = parse_load_args({kUrl, "--clients", "2", "--format=1.0"});
  ASSERT_TRUE(l) << l.status().message();
  EXPECT_EQ(l->request.format_minor, 0u);
  const std::string newer = "1." + std::to_string(kPmVersionMinor + 1);
  for (const std::string& bad : {std::string("2.0"), std::string("1"), std::string("1."),
                                 std::string("1.x"), std::string("1.3.1"), newer, std::string("")}) {
    Result<FetchArgs> b = parse_fetch_args({kUrl, "--format", bad});
    ASSERT_FALSE(b) << bad;
    EXPECT_NE(b.status().message().find("--format takes a format version from 1.0 to 1."),
              std::string::npos)
        << b.status().message();
  }
}

TEST(FetchArgsTest, ErrorAndBytesLimits) {
  Result<FetchArgs> e = parse_fetch_args({kUrl, "--error", "0.01"});
  ASSERT_TRUE(e);
  EXPECT_EQ(e->request.max_error, 0.01);
  EXPECT_EQ(e->target.kind, cli::LodTarget::Kind::kMaxError);
  Result<FetchArgs> b = parse_fetch_args({kUrl, "--bytes", "1.5M"});
  ASSERT_TRUE(b);
  EXPECT_EQ(b->request.max_bytes, 1500000u);
  EXPECT_EQ(b->target.kind, cli::LodTarget::Kind::kAll);
}

TEST(FetchArgsTest, RejectsBadCommandLines) {
  const std::pair<std::vector<std::string>, const char*> cases[] = {
      {{}, "no URL"},
      {{kUrl, kUrl}, "more than one URL"},
      {{kUrl, "--bogus"}, "unknown option '--bogus'"},
      {{kUrl, "--faces"}, "--faces needs a value"},
      {{kUrl, "--faces", "x"}, "--faces"},
      {{kUrl, "--faces", "5", "--error", "1"}, "at most one"},
      {{kUrl, "--rate", "5q"}, "--rate"},
      {{kUrl, "--snapshots", "5"}, "needs -o"},
      {{kUrl, "-o", "a.ply", "--snapshots", "0,5"}, "(0, 100]"},
      {{kUrl, "-o", "a.ply", "--snapshots", "5,,6"}, "(0, 100]"},
      {{kUrl, "-o", "a.ply", "--snapshots", "101"}, "(0, 100]"},
      {{kUrl, "-o", "a.stl"}, "must end in .ply or .obj"},
      {{kUrl, "--quiet=1"}, "takes no value"},
      {{"ftp://h/v1/stream/x"}, "unknown scheme"},
  };
  for (const auto& [args, what] : cases) {
    Result<FetchArgs> a = parse_fetch_args(args);
    ASSERT_FALSE(a) << what;
    EXPECT_EQ(a.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(a.status().message().find(what), std::string::npos) << a.status().message();
  }
}

TEST(FetchArgsTest, SnapshotPaths) {
  EXPECT_EQ(snapshot_path("out/bunny.ply", 5), "out/bunny-5pct.ply");
  EXPECT_EQ(snapshot_path("b.obj", 2.5), "b-2.5pct.obj");
  EXPECT_EQ(snapshot_path("b.PLY", 100), "b-100pct.PLY");
}

TEST(LoadArgsTest, ParsesEveryOption) {
  Result<LoadArgs> a = parse_load_args({kUrl, "--clients", "1000", "--duration", "5", "--ramp",
                                        "2", "--rate", "1M", "--drop", "0.3", "--discard",
                                        "--threads", "3", "--json", "--seed", "7"});
  ASSERT_TRUE(a) << a.status().message();
  EXPECT_EQ(a->clients, 1000u);
  EXPECT_EQ(a->duration, 5);
  EXPECT_EQ(a->ramp, 2);
  EXPECT_EQ(a->request.rate, 1000000u);
  EXPECT_EQ(a->drop, 0.3);
  EXPECT_TRUE(a->discard);
  EXPECT_EQ(a->threads, 3u);
  EXPECT_TRUE(a->json);
  EXPECT_EQ(a->seed, 7u);
  EXPECT_FALSE(a->reuse_connection);
  Result<LoadArgs> b = parse_load_args({kUrl, "--clients", "2", "--reuse-connection"});
  ASSERT_TRUE(b) << b.status().message();
  EXPECT_TRUE(b->reuse_connection);
  EXPECT_FALSE(parse_load_args({kUrl, "--clients", "2", "--reuse-connection=1"}));
}

TEST(LoadArgsTest, StreamsDefaultToOnePerClient) {
  Result<LoadArgs> a = parse_load_args({kUrl, "--clients", "4"});
  ASSERT_TRUE(a);
  EXPECT_EQ(a->streams, 4u);
  EXPECT_EQ(a->threads, 2u);
  Result<LoadArgs> b = parse_load_args({kUrl, "--clients", "4", "--streams", "10"});
  ASSERT_TRUE(b);
  EXPECT_EQ(b->streams, 10u);
}

TEST(LoadArgsTest, APmFileUrlIsLoadedByHttp) {
  Result<LoadArgs> a = parse_load_args({"https://cdn.example/m/bunny.pm", "--clients", "3", "--discard",
                                        "--reuse-connection", "--drop", "0.5"});
  ASSERT_TRUE(a) << a.status().message();
  EXPECT_TRUE(is_file_url(a->request.url));
  EXPECT_TRUE(a->request.url.tls);
  EXPECT_TRUE(a->discard);
  EXPECT_TRUE(a->reuse_connection);
}

TEST(LoadArgsTest, RejectsBadCommandLines) {
  const std::pair<std::vector<std::string>, const char*> cases[] = {
      {{"--clients", "2"}, "no URL"},
      {{kUrl}, "--clients N is required"},
      {{kUrl, "--clients", "0"}, "--clients must be in"},
      {{kUrl, "--clients", "2", "--threads", "0"}, "--threads must be in"},
      {{kUrl, "--clients", "2", "--drop", "1.5"}, "probability"},
      {{kUrl, "--clients", "2", "--drop", "-0.1"}, "--drop"},
      {{kUrl, "--clients", "2", "--duration", "1", "--streams", "3"}, "not both"},
      {{kUrl, "--clients", "2", "--streams", "0"}, "--streams must be at least 1"},
      {{kUrl, "--clients", "2", "--duration", "0"}, "--duration must be > 0"},
      {{kUrl, "--clients", "2", "--frobnicate"}, "unknown option"},
      {{"http://127.0.0.1:8080/v1/models/bunny.pm", "--clients", "2", "--rate", "10k"}, "does not pace"},
  };
  for (const auto& [args, what] : cases) {
    Result<LoadArgs> a = parse_load_args(args);
    ASSERT_FALSE(a) << what;
    EXPECT_NE(a.status().message().find(what), std::string::npos) << a.status().message();
  }
}

}  // namespace
}  // namespace pm::net
