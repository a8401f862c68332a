// ModelBytes (server/net/model_bytes.h): a model's bytes held once, in an unlinked spool file or
// a sealed read-only memfd that sendfile(2) and ordinary writes share, or in a plain buffer when
// there is neither.
#include "server/net/model_bytes.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/magic.h>
#include <sys/stat.h>
#include <sys/vfs.h>
#include <unistd.h>

#include <cerrno>
#include <filesystem>
#include <numeric>

namespace pm {
namespace {

std::vector<uint8_t> sample(size_t n) {
  std::vector<uint8_t> v(n);
  std::iota(v.begin(), v.end(), uint8_t(7));
  return v;
}

TEST(ModelBytesTest, AdoptKeepsTheBytesInASealedMemfd) {
  const std::vector<uint8_t> expected = sample(70000);
  const ModelBytes b = ModelBytes::adopt(expected);
  ASSERT_EQ(b.size(), expected.size());
  EXPECT_TRUE(std::equal(expected.begin(), expected.end(), b.data()));
  ASSERT_TRUE(b.has_file());  // Linux >= 3.17 has memfd_create and sealing

  // The file holds the same bytes that data() shows (sendfile reads the file)...
  std::vector<uint8_t> read_back(expected.size());
  ASSERT_EQ(::pread(b.fd(), read_back.data(), read_back.size(), 0), ssize_t(read_back.size()));
  EXPECT_EQ(read_back, expected);
  // ...and nothing can change them any more.
  const uint8_t byte = 0;
  EXPECT_EQ(::pwrite(b.fd(), &byte, 1, 0), -1);
  EXPECT_EQ(errno, EPERM);
  EXPECT_EQ(::ftruncate(b.fd(), 10), -1);
  EXPECT_NE(::fcntl(b.fd(), F_GET_SEALS) & F_SEAL_WRITE, 0);
}

bool sealed(const ModelBytes& b) {
  const int seals = ::fcntl(b.fd(), F_GET_SEALS);  // -1 for a file that is not a memfd
  return seals >= 0 && (seals & F_SEAL_WRITE) != 0;
}

TEST(ModelBytesTest, AdoptWithASpoolFolderUsesAnUnlinkedFileThere) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::current_path() / "model_bytes_spool_test";
  fs::remove_all(dir);
  ASSERT_TRUE(fs::create_directory(dir));
  const std::vector<uint8_t> expected = sample(300000);
  {
    const ModelBytes b = ModelBytes::adopt(expected, dir.string());
    ASSERT_TRUE(b.has_file());
    EXPECT_TRUE(std::equal(expected.begin(), expected.end(), b.data()));
    std::vector<uint8_t> read_back(expected.size());
    ASSERT_EQ(::pread(b.fd(), read_back.data(), read_back.size(), 0), ssize_t(read_back.size()));
    EXPECT_EQ(read_back, expected);
    struct statfs where;
    ASSERT_EQ(::statfs(dir.c_str(), &where), 0);
    struct stat st;
    ASSERT_EQ(::fstat(b.fd(), &st), 0);
    if (where.f_type == TMPFS_MAGIC) {
      EXPECT_EQ(spool_problem(dir.string()), "tmpfs: memfds instead");
      EXPECT_TRUE(sealed(b));  // on tmpfs a sealed memfd is the same pages
    } else {
      EXPECT_EQ(spool_problem(dir.string()), "");
      EXPECT_FALSE(sealed(b));
      EXPECT_TRUE(S_ISREG(st.st_mode));
      EXPECT_EQ(st.st_nlink, 0u);  // no name: nothing else opens it, nothing stays on disk
      EXPECT_EQ(st.st_size, off_t(expected.size()));
      struct stat dir_st;
      ASSERT_EQ(::stat(dir.c_str(), &dir_st), 0);
      EXPECT_EQ(st.st_dev, dir_st.st_dev);  // on the spool folder's file system
    }
    EXPECT_TRUE(fs::is_empty(dir));
  }
  // A folder that cannot hold it: a sealed memfd, as without one.
  EXPECT_EQ(spool_problem((dir / "missing").string()),
            "cannot create a file there: No such file or directory");
  const ModelBytes b = ModelBytes::adopt(expected, (dir / "missing").string());
  ASSERT_TRUE(b.has_file());
  EXPECT_TRUE(sealed(b));
  EXPECT_TRUE(std::equal(expected.begin(), expected.end(), b.data()));
  fs::remove_all(dir);
}

TEST(ModelBytesTest, FileContainsOnlySlicesOfTheFile) {
  const ModelBytes b = ModelBytes::adopt(sample(4096));
  ASSERT_TRUE(b.has_file());
  const uint8_t* p = b.data();
  EXPECT_TRUE(b.file_contains(p, 4096));
  EXPECT_TRUE(b.file_contains(p + 4000, 96));
  EXPECT_FALSE(b.file_contains(p + 4000, 97));  // runs past the end
  EXPECT_FALSE(b.file_contains(p - 1, 2));      // starts before it
  EXPECT_FALSE(b.file_contains(p, size_t(-1)));
  const uint8_t elsewhere[4] = {};
  EXPECT_FALSE(b.file_contains(elsewhere, sizeof elsewhere));
  EXPECT_EQ(b.offset_of(p + 123), 123u);
}

TEST(ModelBytesTest, InMemoryBytesHaveNoFile) {
  const std::vector<uint8_t> expected = sample(1000);
  const ModelBytes b = ModelBytes::in_memory(expected);
  EXPECT_FALSE(b.has_file());
  EXPECT_EQ(b.fd(), -1);
  EXPECT_FALSE(b.file_contains(b.data(), 1));  // every write copies
  ASSERT_EQ(b.size(), expected.size());
  EXPECT_TRUE(std::equal(expected.begin(), expected.end(), b.data()));
  EXPECT_FALSE(ModelBytes::adopt({}).has_file());
  EXPECT_EQ(ModelBytes::adopt({}).size(), 0u);
}

TEST(ModelBytesTest, MovesKeepTheSameBytes) {
  for (const bool file : {true, false}) {
    const std::vector<uint8_t> expected = sample(5000);
    ModelBytes a = file ? ModelBytes::adopt(expected) : ModelBytes::in_memory(expected);
    const uint8_t* data = a.data();
    const int fd = a.fd();
    ModelBytes b(std::move(a));
    EXPECT_EQ(b.data(), data) << file;  // no copy: the mapping or the buffer moved
    EXPECT_EQ(b.fd(), fd);
    EXPECT_EQ(a.size(), 0u);
    EXPECT_EQ(a.fd(), -1);
    ModelBytes c;
    c = std::move(b);
    ASSERT_EQ(c.size(), expected.size());
    EXPECT_TRUE(std::equal(expected.begin(), expected.end(), c.data())) << file;
    EXPECT_EQ(c.has_file(), file);
  }
}

}  // namespace
}  // namespace pm
