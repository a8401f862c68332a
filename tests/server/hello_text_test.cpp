// The hello message built from the model's cached prefix (server/net/hello_text.h): valid JSON
// with every field of PROTOCOL.md section 6, for any from_batch and rate, and for an id that
// JSON must escape.
#include <gtest/gtest.h>

#include <cstdio>
#include <limits>

#include "server/net/hello_text.h"
#include "server/net/model.h"
#include "server_fixture.h"

namespace pm {
namespace {

using test::json;
using test::ServerModels;

TEST(HelloTextTest, HasTheModelsFieldsAndTheStreamsOwn) {
  const test::TestModel& m = ServerModels::get()["bunny"];
  for (const char* id : {"bunny", "a\"b\\c"}) {
    Result<std::shared_ptr<const Model>> model = index_model(id, "x.pm", m.bytes, false);
    ASSERT_TRUE(model) << model.status().message();
    char checksum[12];
    std::snprintf(checksum, sizeof checksum, "%08x", m.header.finest_checksum);
    const std::string version =
        std::to_string(m.header.version_major) + "." + std::to_string(m.header.version_minor);
    std::string text = "left over from an earlier, longer stream message";
    for (uint32_t from_batch : {0u, 7u, std::numeric_limits<uint32_t>::max()}) {
      for (uint64_t rate : {uint64_t(0), uint64_t(65536), std::numeric_limits<uint64_t>::max()}) {
        hello_text(text, (*model)->hello_prefix, from_batch, rate);
        const json expected = {{"type", "hello"},
                               {"model", id},
                               {"version", version},
                               {"bytes", m.bytes.size()},
                               {"batches", m.header.batch_count},
                               {"from_batch", from_batch},
                               {"finest_checksum", checksum},
                               {"rate", rate}};
        EXPECT_EQ(json::parse(text), expected) << text;
      }
    }
  }
}

}  // namespace
}  // namespace pm
