// Atomic writes never leave a partial file; memory maps see the written bytes.
#include "core/file.h"

#include <gtest/gtest.h>

#include <filesystem>

namespace gala {
namespace {

namespace fs = std::filesystem;

class FileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("gala_file_test_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(FileTest, CommitPublishesAndMapSeesBytes) {
  const std::string path = (dir_ / "a.bin").string();
  ASSERT_TRUE(write_file_atomic(path, "hello shard").is_ok());
  auto m = MappedFile::open(path);
  ASSERT_TRUE(m.is_ok()) << m.status().to_string();
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(m->data()), m->size()), "hello shard");
  auto text = read_file(path);
  ASSERT_TRUE(text.is_ok());
  EXPECT_EQ(*text, "hello shard");
}

TEST_F(FileTest, AbandonedWriteLeavesNothing) {
  const std::string path = (dir_ / "b.bin").string();
  {
    auto f = AtomicFile::create(path);
    ASSERT_TRUE(f.is_ok());
    ASSERT_TRUE(f->write("partial").is_ok());
    EXPECT_TRUE(fs::exists(f->temp_path()));
  }  // destroyed without commit, as when a job is killed between writes
  EXPECT_FALSE(fs::exists(path));
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(FileTest, MissingFileIsNotFoundWithPath) {
  auto r = read_file((dir_ / "nope").string());
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
  EXPECT_NE(r.status().to_string().find("nope"), std::string::npos);
}

TEST_F(FileTest, MappingAFolderSaysItIsAFolder) {
  // e.g. a folder named like a shard: mmap alone would fail with "No such device"
  const std::string path = (dir_ / "x.gshard").string();
  fs::create_directories(path);
  const auto m = MappedFile::open(path);
  ASSERT_FALSE(m.is_ok());
  EXPECT_EQ(m.status().code(), StatusCode::kIoError);
  EXPECT_EQ(m.status().where().path, path);
  EXPECT_NE(m.status().message().find("is a folder"), std::string::npos) << m.status().to_string();
}

TEST_F(FileTest, StaleTemporariesAreRemoved) {
  ASSERT_TRUE(write_file_atomic((dir_ / "keep.bin").string(), "x").is_ok());
  ASSERT_TRUE(write_file_atomic((dir_ / "c.bin.tmp-123-0").string(), "junk").is_ok());
  EXPECT_EQ(remove_stale_temporaries(dir_.string()), 1);
  EXPECT_TRUE(fs::exists(dir_ / "keep.bin"));
}

}  // namespace
}  // namespace gala
