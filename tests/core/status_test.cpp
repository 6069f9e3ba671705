// Status formatting, context merging and exit codes.
#include "core/status.h"

#include <gtest/gtest.h>

#include <type_traits>

#include "core/side.h"

namespace gala {
namespace {

TEST(StatusTest, OkHasExitCodeZero) {
  EXPECT_TRUE(Status::ok().is_ok());
  EXPECT_EQ(exit_code(Status::ok()), 0);
  EXPECT_EQ(Status::ok().to_string(), "ok");
}

TEST(StatusTest, UsageMapsToTwoOthersToOne) {
  EXPECT_EQ(exit_code(usage_error("missing input")), 2);
  EXPECT_EQ(exit_code(data_loss("bad checksum")), 1);
  EXPECT_EQ(exit_code(invalid_argument("nan")), 1);
}

TEST(StatusTest, ContextPrintsOnlySetPartsInOrder) {
  Status s = invalid_argument("value is NaN", {.field = "points"});
  s.with_frame(12).with_episode("ep7").with_path("/data/a.gshard");
  EXPECT_EQ(s.to_string(), "value is NaN, /data/a.gshard, episode ep7, frame 12, field points");
  ErrorContext side{.side = Side::kRight};
  s.with(side);
  EXPECT_EQ(s.where().to_string(), "/data/a.gshard, episode ep7, frame 12, side right, field points");
}

TEST(StatusTest, InnerContextWins) {
  Status s = not_found("joint missing", {.field = "finger_joint"});
  s.with_field("outer");
  EXPECT_EQ(s.where().field, "finger_joint");
}

Result<int> parse_positive(int v) {
  if (v <= 0) return invalid_argument("not positive: " + std::to_string(v));
  return v;
}

Status twice(int v, int* out) {
  GALA_ASSIGN_OR_RETURN(int x, parse_positive(v));
  *out = 2 * x;
  return Status::ok();
}

TEST(StatusTest, AssignOrReturnPropagates) {
  int out = 0;
  EXPECT_TRUE(twice(4, &out).is_ok());
  EXPECT_EQ(out, 8);
  Status s = twice(-1, &out);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), "not positive: -1");
}

TEST(StatusTest, ValueOrThrowCarriesStatus) {
  try {
    value_or_throw(parse_positive(0));
    FAIL() << "expected a throw";
  } catch (const StatusError& e) {
    EXPECT_EQ(e.status().code(), StatusCode::kInvalidArgument);
    EXPECT_STREQ(e.what(), "not positive: 0");
  }
}

}  // namespace
TEST(ResultTest, BuiltFromAnOkStatusIsAnInternalError) {
  const Result<int> r = Status::ok();
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInternal);
}

TEST(ResultTest, ValueOfAnErrorThrowsItsStatus) {
  Result<int> r = not_found("no such episode", {.episode = "e3"});
  try {
    (void)r.value();
    FAIL() << "value() of an error returned";
  } catch (const StatusError& e) {
    EXPECT_EQ(e.status().code(), StatusCode::kNotFound);
    EXPECT_EQ(e.status().where().episode, "e3");
  }
}

TEST(ResultTest, BoolResultsAreReadThroughValue) {
  const Result<bool> no = false;
  ASSERT_TRUE(no.is_ok());  // an ok Result holding false
  EXPECT_FALSE(*no);
  static_assert(!std::is_constructible_v<bool, Result<bool>>, "no conversion to bool");
}

TEST(SideTest, NamesParseBackAndIndexTheArrays) {
  for (const Side side : kSides) {
    const Result<Side> parsed = parse_side(to_string(side));
    ASSERT_TRUE(parsed.is_ok());
    EXPECT_EQ(*parsed, side);
    EXPECT_EQ(side_at(index_of(side)), side);
    EXPECT_NE(opposite(side), side);
  }
  EXPECT_EQ(index_of(Side::kLeft), 0);
  EXPECT_EQ(index_of(Side::kRight), 1);
  const Result<Side> bad = parse_side("Right");
  ASSERT_FALSE(bad.is_ok());
  EXPECT_EQ(bad.status().message(), "unknown side 'Right' (expected left or right)");
}

}  // namespace gala
