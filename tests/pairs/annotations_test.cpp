// The one annotation reader (pairs/annotations.h) that gala-encode, gala-features,
// gala-probe and gala-retrieval share.
#include "pairs/annotations.h"

#include <gtest/gtest.h>

#include "core/file.h"
#include "temp_dir.h"

namespace gala::pairs {
namespace {

const std::filesystem::path& dir() {
  static const auto d = test_support::scratch_dir("annotations");
  return d;
}

std::string write(const std::string& name, const std::string& text) {
  const std::string path = (dir() / name).string();
  throw_if_error(write_file_atomic(path, text));
  return path;
}

TEST(AnnotationsTest, ReadsEveryKeyAndSkipsBlankLines) {
  const auto path = write("ann.jsonl",
                          "{\"episode\": \"xhand-007\", \"start\": 120, \"label\": \"grasp\", \"goal\": 131, "
                          "\"embodiment\": \"xhand\", \"side\": \"right\", \"note\": \"ignored\"}\n"
                          "\n  \n"
                          "{\"episode\": \"mano-1\", \"start\": 0, \"label\": \"release\"}\n");
  const auto a = value_or_throw(read_annotations(path));
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[0].episode, "xhand-007");
  EXPECT_EQ(a[0].start, 120);
  EXPECT_EQ(a[0].goal, 131);
  EXPECT_EQ(a[0].label, "grasp");
  EXPECT_EQ(a[0].embodiment, "xhand");
  EXPECT_EQ(a[0].side, "right");
  EXPECT_EQ(a[0].line, 1);
  EXPECT_EQ(a[1].line, 4);  // blank lines are counted
  EXPECT_FALSE(a[1].goal.has_value());
  EXPECT_TRUE(a[1].embodiment.empty());
}

TEST(AnnotationsTest, LabelIsRequiredOnlyWhenAsked) {
  const auto path = write("nolabel.jsonl", "{\"episode\": \"e\", \"start\": 3, \"goal\": 9}\n");
  const auto free = value_or_throw(read_annotations(path, /*require_label=*/false));
  ASSERT_EQ(free.size(), 1u);
  EXPECT_TRUE(free[0].label.empty());
  const auto r = read_annotations(path, /*require_label=*/true);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().message(), "line 1: \"label\" is missing or not a non-empty string");
  EXPECT_EQ(r.status().where().field, "label");
  EXPECT_EQ(r.status().where().path, path);
}

TEST(AnnotationsTest, BadLinesNameTheLineAndKey) {
  const auto error = [](const std::string& line) {
    const auto r = read_annotations(write("bad.jsonl", "{\"episode\": \"e\", \"start\": 1, \"label\": \"x\"}\n" + line));
    EXPECT_FALSE(r.is_ok()) << line;
    return r.is_ok() ? std::string() : r.status().where().field + " | " + r.status().message();
  };
  EXPECT_EQ(error("[1, 2]"), " | line 2: an annotation is a JSON object");
  EXPECT_EQ(error("{\"start\": 1, \"label\": \"x\"}"),
            "episode | line 2: \"episode\" (an episode id) is missing or not a non-empty string");
  EXPECT_EQ(error("{\"episode\": \"e\", \"start\": 1.5, \"label\": \"x\"}"),
            "start | line 2: \"start\" (the start frame) is missing or not an integer");
  EXPECT_EQ(error("{\"episode\": \"e\", \"start\": 4294967296, \"label\": \"x\"}"),
            "start | line 2: \"start\" (the start frame) is missing or not an integer");
  EXPECT_EQ(error("{\"episode\": \"e\", \"start\": 1, \"label\": \"x\", \"goal\": \"9\"}"),
            "goal | line 2: \"goal\" is not an integer frame");
  EXPECT_EQ(error("{\"episode\": \"e\", \"start\": 1, \"label\": \"x\", \"side\": \"both\"}"),
            "side | line 2: \"side\" is not \"left\" or \"right\"");
  EXPECT_NE(error("{\"episode\": ").find("line 2: "), std::string::npos);  // JSON syntax, with the parser's words
  EXPECT_FALSE(read_annotations((dir() / "missing.jsonl").string()).is_ok());
}

}  // namespace
}  // namespace gala::pairs
