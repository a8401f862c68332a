// The viewer's files (pmstream-server --web, server/net/web_files.h): what the list may name,
// and the /web/ routes over real loopback sockets.
#include "server/net/web_files.h"

#include <gtest/gtest.h>

#include <fstream>

#include "server_test_util.h"

namespace pm {
namespace {

namespace fs = std::filesystem;
namespace bhttp = boost::beast::http;

void write_text(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << text;
}

// A folder with a page, a script and a wasm file, listed with a comment and a blank line.
void make_site(const fs::path& dir) {
  write_text(dir / "viewer/index.html", "<!doctype html><title>v</title>");
  write_text(dir / "src/a.js", "export const a = 1;\n");
  write_text(dir / "lib/d@1/x.wasm", std::string("\0asm\1\0\0\0", 8));
  write_text(dir / "secret.js", "not listed\n");
  write_text(dir / "served-files.txt",
             "# the files\nviewer/index.html\n\nsrc/a.js\r\nlib/d@1/x.wasm\n");
}

TEST(WebFilesTest, ServesTheListedFilesWithTheirTypes) {
  test::TempDir dir("web-ok");
  make_site(dir.path());
  Result<WebFiles> web = WebFiles::load(dir.str());
  ASSERT_TRUE(web) << web.status().message();
  EXPECT_EQ(web->count(), 3u);
  const WebFile* page = web->find("viewer/index.html");
  ASSERT_NE(page, nullptr);
  EXPECT_EQ(page->body, "<!doctype html><title>v</title>");
  EXPECT_EQ(page->content_type, "text/html; charset=utf-8");
  ASSERT_NE(web->find("src/a.js"), nullptr);
  EXPECT_EQ(web->find("src/a.js")->content_type, "text/javascript; charset=utf-8");
  ASSERT_NE(web->find("lib/d@1/x.wasm"), nullptr);
  EXPECT_EQ(web->find("lib/d@1/x.wasm")->body.size(), 8u);
  EXPECT_EQ(web->find("lib/d@1/x.wasm")->content_type, "application/wasm");
  EXPECT_NE(page->etag, web->find("src/a.js")->etag);
  // Only what is listed, looked up as sent: no decoding, no path arithmetic.
  for (const char* p : {"secret.js", "served-files.txt", "viewer/", "viewer", "", "src//a.js",
                        "./src/a.js", "src/../src/a.js", "src%2fa.js", "/src/a.js"}) {
    EXPECT_EQ(web->find(p), nullptr) << p;
  }
}

TEST(WebFilesTest, RefusesListedPathsThatCouldLeaveTheFolder) {
  const std::vector<std::string> bad = {"../outside.js", "/etc/passwd.txt", "src/../a.js",
                                        "src//a.js", "./a.js", "a b.js", "a%2e.js", "a\\b.js",
                                        "src/./a.js", "a.js/"};
  for (const std::string& line : bad) {
    test::TempDir dir("web-bad");
    write_text(dir.path() / "a.js", "1");
    write_text(dir.path() / "served-files.txt", "a.js\n" + line + "\n");
    Result<WebFiles> web = WebFiles::load(dir.str());
    ASSERT_FALSE(web) << line;
    EXPECT_NE(web.status().message().find("served-files.txt:2: \"" + line + "\""), std::string::npos)
        << web.status().message();
  }
}

TEST(WebFilesTest, ASymbolicLinkMayNotLeadOutsideTheFolder) {
  test::TempDir outside("web-outside");
  write_text(outside.path() / "secret.js", "secret");
  test::TempDir dir("web-link");
  write_text(dir.path() / "real.js", "inside");
  fs::create_symlink(outside.path() / "secret.js", dir.path() / "out.js");
  fs::create_symlink(dir.path() / "real.js", dir.path() / "in.js");
  write_text(dir.path() / "served-files.txt", "in.js\n");
  Result<WebFiles> web = WebFiles::load(dir.str());
  ASSERT_TRUE(web) << web.status().message();
  EXPECT_EQ(web->find("in.js")->body, "inside");
  write_text(dir.path() / "served-files.txt", "in.js\nout.js\n");
  web = WebFiles::load(dir.str());
  ASSERT_FALSE(web);
  EXPECT_NE(web.status().message().find(":2: \"out.js\" leads outside"), std::string::npos)
      << web.status().message();
}

TEST(WebFilesTest, OtherMistakesInTheListAreClearErrors) {
  struct Case {
    std::string list;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {"missing.js\n", ":1: \"missing.js\": "},
      {"tool.exe\n", ":1: \"tool.exe\": not a type the server serves"},
      {"a.js\na.js\n", ":2: \"a.js\" is listed twice"},
      {"dir.js\n", ":1: \"dir.js\" is not a regular file"},
      {"# nothing\n\n", "lists no file"},
  };
  for (const Case& c : cases) {
    test::TempDir dir("web-mistake");
    write_text(dir.path() / "a.js", "1");
    fs::create_directories(dir.path() / "dir.js");
    write_text(dir.path() / "served-files.txt", c.list);
    Result<WebFiles> web = WebFiles::load(dir.str());
    ASSERT_FALSE(web) << c.list;
    EXPECT_NE(web.status().message().find(c.expected), std::string::npos) << web.status().message();
  }
  // Limits: files and bytes.
  test::TempDir dir("web-limits");
  write_text(dir.path() / "a.js", std::string(100, 'x'));
  write_text(dir.path() / "b.js", std::string(100, 'y'));
  write_text(dir.path() / "served-files.txt", "a.js\nb.js\n");
  WebFileLimits small;
  small.max_file_bytes = 99;
  EXPECT_NE(WebFiles::load(dir.str(), small).status().message().find(":1: \"a.js\": over the size limit"),
            std::string::npos);
  small = {};
  small.max_total_bytes = 150;
  EXPECT_NE(WebFiles::load(dir.str(), small).status().message().find(":2: \"b.js\": over the size limit"),
            std::string::npos);
  small = {};
  small.max_files = 1;
  EXPECT_NE(WebFiles::load(dir.str(), small).status().message().find(":2: more than 1 files"),
            std::string::npos);
  // No list, no folder.
  std::filesystem::remove(dir.path() / "served-files.txt");
  EXPECT_NE(WebFiles::load(dir.str()).status().message().find("cannot read the list"), std::string::npos);
  EXPECT_NE(WebFiles::load(dir.str() + "/nope").status().message().find("not a folder"), std::string::npos);
}

class WebRouteTest : public ::testing::Test {
 protected:
  static bhttp::response<bhttp::string_body> get(
      uint16_t port, const std::string& target,
      const std::vector<std::pair<bhttp::field, std::string>>& headers = {},
      bhttp::verb method = bhttp::verb::get) {
    return test::http_request(port, target, headers, method);
  }
};

TEST_F(WebRouteTest, ServesTheListedFilesAndNothingElse) {
  test::TempDir models("web-models");
  test::TempDir site("web-site");
  make_site(site.path());
  ServerOptions o = test::test_options(models.str());
  o.web_dir = site.str();
  o.token = "secret";  // the pages are public; the models they fetch are not
  auto server = test::start_server(o);
  ASSERT_NE(server, nullptr);
  const uint16_t port = server->port();

  auto r = get(port, "/web/viewer/index.html");
  EXPECT_EQ(r.result_int(), 200);
  EXPECT_EQ(r.body(), "<!doctype html><title>v</title>");
  EXPECT_EQ(r[bhttp::field::content_type], "text/html; charset=utf-8");
  EXPECT_EQ(r[bhttp::field::cache_control], "no-cache");
  const std::string etag(r[bhttp::field::etag]);
  ASSERT_FALSE(etag.empty());
  r = get(port, "/web/viewer/index.html", {{bhttp::field::if_none_match, etag}});
  EXPECT_EQ(r.result_int(), 304);
  EXPECT_TRUE(r.body().empty());
  r = get(port, "/web/src/a.js?v=2", {}, bhttp::verb::head);
  EXPECT_EQ(r.result_int(), 200);
  EXPECT_EQ(r[bhttp::field::content_length], "20");
  r = get(port, "/web/lib/d@1/x.wasm");
  EXPECT_EQ(r[bhttp::field::content_type], "application/wasm");
  EXPECT_EQ(r.body().size(), 8u);
  r = get(port, "/");
  EXPECT_EQ(r.result_int(), 302);
  EXPECT_EQ(r[bhttp::field::location], "/web/viewer/index.html");
  // Unlisted files, the list itself, and paths that try to climb out: all 404.
  for (const char* target : {"/web/secret.js", "/web/served-files.txt", "/web/../secret.js",
                             "/web/%2e%2e/secret.js", "/web/src/../secret.js", "/web/",
                             "/web/viewer/", "/web//etc/passwd", "/web/src%2fa.js"}) {
    EXPECT_EQ(get(port, target).result_int(), 404) << target;
  }
  EXPECT_EQ(get(port, "/web/src/a.js", {}, bhttp::verb::post).result_int(), 405);
  // The token still guards the models.
  EXPECT_EQ(get(port, "/v1/models").result_int(), 401);
}

TEST_F(WebRouteTest, WithoutWebThereIsNoViewer) {
  test::TempDir models("web-none");
  auto server = test::start_server(test::test_options(models.str()));
  ASSERT_NE(server, nullptr);
  EXPECT_EQ(get(server->port(), "/").result_int(), 404);
  EXPECT_EQ(get(server->port(), "/web/viewer/index.html").result_int(), 404);
}

TEST_F(WebRouteTest, ABadWebFolderStopsTheServerFromStarting) {
  test::TempDir models("web-badstart");
  test::TempDir site("web-badsite");
  write_text(site.path() / "served-files.txt", "../models/x.js\n");
  ServerOptions o = test::test_options(models.str());
  o.web_dir = site.str();
  Result<std::unique_ptr<Server>> s = Server::create(o);
  ASSERT_FALSE(s);
  EXPECT_NE(s.status().message().find("served-files.txt:1"), std::string::npos) << s.status().message();
}

}  // namespace
}  // namespace pm
