// Retrieval metrics against a ranking worked out by hand; items built from annotations
// and latent-code sidecars (features, embodiments, errors); gala-retrieval as a program.
#include "temp_dir.h"
#include "eval/retrieval.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <stdexcept>

#include "core/file.h"
#include "pairs/features.h"
#include "pairs/latent_codes.h"
#include "shard/synthetic.h"
#include "shard/writer.h"
#include "tool_run.h"

namespace gala::eval {
namespace {

namespace fs = std::filesystem;

// A: a1 grasp (1,0), a2 release (0,1); B: b1 grasp (1,0), b2 release (0,1), b3 grasp (0.6,0.8).
// A→B: a1 ranks b1,b3,b2 (R@1 1, P@3 2/3, AP 1); a2 ranks b2,b3,b1 (1, 1/3, 1)
//      → macro over classes R@1 1, P 1/2, mAP 1.
// B→A: b1 ranks a1,a2 (1, 1/2, 1); b2 ranks a2,a1 (1, 1/2, 1); b3 ranks a2,a1 (0, 1/2, 1/2)
//      → grasp (0.5, 0.5, 0.75), release (1, 0.5, 1) → R@1 0.75, P 0.5, mAP 0.875.
std::vector<RetrievalItem> worked_example() {
  return {{"A", "grasp", {1, 0}},
          {"A", "release", {0, 1}},
          {"B", "grasp", {1, 0}},
          {"B", "release", {0, 1}},
          {"B", "grasp", {0.6f, 0.8f}}};
}

TEST(RetrievalTest, MatchesTheWorkedExample) {
  auto r = cross_embodiment_retrieval(worked_example());
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  ASSERT_EQ(r->pairs.size(), 2u);
  const auto& ab = r->pairs[0];
  EXPECT_EQ(ab.query_embodiment, "A");
  EXPECT_DOUBLE_EQ(ab.recall_at_1, 1.0);
  EXPECT_NEAR(ab.precision_at_k, 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(ab.mean_ap, 1.0);
  const auto& ba = r->pairs[1];
  EXPECT_DOUBLE_EQ(ba.recall_at_1, 0.75);
  EXPECT_NEAR(ba.precision_at_k, 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(ba.mean_ap, 0.875);
  EXPECT_DOUBLE_EQ(r->recall_at_1, 0.875);
  EXPECT_NEAR(r->precision_at_k, 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(r->mean_ap, 0.9375);
  EXPECT_NE(r->to_text().find("87.50"), std::string::npos) << r->to_text();
}

// Three embodiments (A, B robots; H human), three classes, features unit vectors at
// the angles below (cosine ranks by angular distance; no two distances tie):
//   A: a1 grasp 0°, a2 release 90°, a3 lift 180°
//   B: b1 grasp 10°, b2 release 165°, b3 lift 100°, b4 grasp 60°
//   H: h1 grasp 40°, h2 lift 200°
// Per directed pair, (R@1, P@5, AP) per query, then macro over classes (k clips to the
// gallery size, so P@5 is the share of positives in the whole gallery here):
//   A→B: a1 b1 b4 b3 b2 (1, 2/4, 1); a2 b3 b4 b2 b1 (0, 1/4, 1/3); a3 b2 b3 b4 b1 (0, 1/4, 1/2)
//        → R@1 1/3, P 1/3, mAP (1 + 1/3 + 1/2)/3 = 11/18
//   A→H: a1 h1 h2 (1, 1/2, 1); a2 skipped (no release in H); a3 h2 h1 (1, 1/2, 1) → 1, 1/2, 1
//   B→A: b1 a1 a2 a3 (1, 1/3, 1); b2 a3 a2 a1 (0, 1/3, 1/2); b3 a2 a3 a1 (0, 1/3, 1/2);
//        b4 a2 a1 a3 (0, 1/3, 1/2) → grasp (1/2, 1/3, 3/4), release, lift (0, 1/3, 1/2)
//        → R@1 1/6, P 1/3, mAP 7/12
//   B→H: b1 h1 h2 (1, 1/2, 1); b2 skipped; b3 h1 h2 (0, 1/2, 1/2); b4 h1 h2 (1, 1/2, 1)
//        → R@1 1/2, P 1/2, mAP 3/4
//   H→A: h1 a1 a2 a3 (1, 1/3, 1); h2 a3 a2 a1 (1, 1/3, 1) → 1, 1/3, 1
//   H→B: h1 b4 b1 b3 b2 (1, 2/4, 1); h2 b2 b3 b4 b1 (0, 1/4, 1/2) → R@1 1/2, P 3/8, mAP 3/4
// Track all (mean over the 6 pairs): R@1 7/12, P 19/48, mAP 169/216.
// Track robot-only (A→B, B→A): R@1 1/4, P 1/3, mAP 43/72.
// P@2 of A→B: a1 (1), a2 (0), a3 (1/2) → 1/2.
std::vector<RetrievalItem> three_embodiments() {
  const auto at = [](const std::string& e, const std::string& label, double deg, const std::string& kind) {
    const double r = deg * 3.14159265358979323846 / 180.0;
    RetrievalItem it{e, label, {float(std::cos(r)), float(std::sin(r))}};
    it.embodiment_kind = kind;
    return it;
  };
  return {at("A", "grasp", 0, "gripper"),   at("A", "release", 90, "gripper"), at("A", "lift", 180, "gripper"),
          at("B", "grasp", 10, "dexterous_hand"), at("B", "release", 165, "dexterous_hand"),
          at("B", "lift", 100, "dexterous_hand"), at("B", "grasp", 60, "dexterous_hand"),
          at("H", "grasp", 40, "human_hand"), at("H", "lift", 200, "human_hand")};
}

const PairMetrics& pair_of(const RetrievalReport& r, const std::string& q, const std::string& g) {
  const auto it = std::find_if(r.pairs.begin(), r.pairs.end(), [&](const PairMetrics& p) {
    return p.query_embodiment == q && p.gallery_embodiment == g;
  });
  if (it == r.pairs.end()) throw std::runtime_error("no pair " + q + " -> " + g);
  return *it;
}

TEST(RetrievalTest, ThreeEmbodimentsThreeClassesMatchTheHandComputedRanking) {
  const auto r = value_or_throw(cross_embodiment_retrieval(three_embodiments()));
  ASSERT_EQ(r.pairs.size(), 6u);
  EXPECT_EQ(r.embodiments, (std::vector<std::string>{"A", "B", "H"}));
  EXPECT_EQ(r.items, 9);
  const struct {
    const char *q, *g;
    double r1, pk, ap;
    int queries, skipped;
  } want[] = {{"A", "B", 1.0 / 3, 1.0 / 3, 11.0 / 18, 3, 0}, {"A", "H", 1, 0.5, 1, 2, 1},
              {"B", "A", 1.0 / 6, 1.0 / 3, 7.0 / 12, 4, 0},  {"B", "H", 0.5, 0.5, 0.75, 3, 1},
              {"H", "A", 1, 1.0 / 3, 1, 2, 0},               {"H", "B", 0.5, 3.0 / 8, 0.75, 2, 0}};
  for (size_t i = 0; i < 6; ++i) {
    const PairMetrics& p = r.pairs[i];
    EXPECT_EQ(p.query_embodiment, want[i].q);
    EXPECT_EQ(p.gallery_embodiment, want[i].g);
    EXPECT_NEAR(p.recall_at_1, want[i].r1, 1e-12) << want[i].q << " -> " << want[i].g;
    EXPECT_NEAR(p.precision_at_k, want[i].pk, 1e-12) << want[i].q << " -> " << want[i].g;
    EXPECT_NEAR(p.mean_ap, want[i].ap, 1e-12) << want[i].q << " -> " << want[i].g;
    EXPECT_EQ(p.queries, want[i].queries);
    EXPECT_EQ(p.skipped, want[i].skipped);
  }
  EXPECT_NEAR(r.recall_at_1, 7.0 / 12, 1e-12);
  EXPECT_NEAR(r.precision_at_k, 19.0 / 48, 1e-12);
  EXPECT_NEAR(r.mean_ap, 169.0 / 216, 1e-12);
  // the JSON has what a heat map needs: every directed pair with its figures
  const auto j = r.to_json();
  EXPECT_EQ(j["track"], "all");
  EXPECT_EQ(j["pairs"].size(), 6u);
  EXPECT_EQ(j["pairs"][3]["query"], "B");
  EXPECT_EQ(j["pairs"][3]["gallery"], "H");
  EXPECT_NEAR(j["pairs"][3]["mean_ap"].get<double>(), 0.75, 1e-12);
  // the top-k cut: P@2 of A→B
  RetrievalOptions k2;
  k2.precision_k = 2;
  EXPECT_NEAR(pair_of(value_or_throw(cross_embodiment_retrieval(three_embodiments(), k2)), "A", "B").precision_at_k,
              0.5, 1e-12);
}

TEST(RetrievalTest, RobotOnlyTrackDropsTheHumanItems) {
  RetrievalOptions o;
  o.track = RetrievalTrack::kRobotOnly;
  const auto r = value_or_throw(cross_embodiment_retrieval(three_embodiments(), o));
  EXPECT_EQ(r.track, RetrievalTrack::kRobotOnly);
  EXPECT_EQ(r.dropped_human, 2);
  EXPECT_EQ(r.items, 7);
  ASSERT_EQ(r.pairs.size(), 2u);
  EXPECT_NEAR(pair_of(r, "A", "B").mean_ap, 11.0 / 18, 1e-12);  // the same pairs score as on the full track
  EXPECT_NEAR(r.recall_at_1, 0.25, 1e-12);
  EXPECT_NEAR(r.precision_at_k, 1.0 / 3, 1e-12);
  EXPECT_NEAR(r.mean_ap, 43.0 / 72, 1e-12);
  EXPECT_EQ(r.to_json()["track"], "robot-only");
  EXPECT_NE(r.to_text().find("track robot-only: 7 items over 2 embodiments (2 human items dropped)"),
            std::string::npos)
      << r.to_text();
  // without a kind the embodiment name decides: "mano" by default, or the names given
  auto items = three_embodiments();
  for (auto& it : items) it.embodiment_kind.clear();
  EXPECT_EQ(value_or_throw(cross_embodiment_retrieval(items, o)).pairs.size(), 6u);  // nothing is human
  for (auto& it : items)
    if (it.embodiment == "H") it.embodiment = "mano";
  EXPECT_NEAR(value_or_throw(cross_embodiment_retrieval(items, o)).mean_ap, 43.0 / 72, 1e-12);
  for (auto& it : items)
    if (it.embodiment == "mano") it.embodiment = "H";
  o.human_embodiments = {"H"};
  EXPECT_EQ(value_or_throw(cross_embodiment_retrieval(items, o)).dropped_human, 2);
  // a kind wins over the name
  items = three_embodiments();
  o.human_embodiments = {"A"};
  EXPECT_EQ(value_or_throw(cross_embodiment_retrieval(items, o)).embodiments, (std::vector<std::string>{"A", "B"}));
  // one robot left: an error that says what the track kept
  o.human_embodiments = kDefaultHumanEmbodiments;
  items.erase(items.begin(), items.begin() + 3);  // no A
  const auto one = cross_embodiment_retrieval(items, o);
  ASSERT_FALSE(one.is_ok());
  EXPECT_EQ(one.status().message(),
            "retrieval across embodiments needs at least two embodiments; the robot-only track keeps B (2 human "
            "items dropped)");
}

TEST(RetrievalTest, ZeroFeaturesAreAnErrorUnlessAllowed) {
  // B's release item has no motion: with the option its cosine is 0 with everything
  auto items = worked_example();
  items[3].feature = {0, 0};
  EXPECT_FALSE(cross_embodiment_retrieval(items).is_ok());
  RetrievalOptions o;
  o.allow_zero_features = true;
  const auto r = value_or_throw(cross_embodiment_retrieval(items, o));
  // A→B: a1 (1,0) ranks b1 (1), b3 (0.6), b2 (0) → AP 1; a2 (0,1) ranks b3 (0.8), b1 (0), b2 (0; tie, later)
  //      → relevance 0 0 1: R@1 0, AP 1/3. Macro: R@1 1/2, mAP 2/3.
  EXPECT_NEAR(pair_of(r, "A", "B").recall_at_1, 0.5, 1e-12);
  EXPECT_NEAR(pair_of(r, "A", "B").mean_ap, 2.0 / 3, 1e-12);
  items[3].feature = {std::nanf(""), 0};
  EXPECT_FALSE(cross_embodiment_retrieval(items, o).is_ok());  // non-finite stays an error
}

TEST(RetrievalTest, CosineIgnoresFeatureScale) {
  auto items = worked_example();
  for (auto& it : items)
    for (auto& v : it.feature) v *= 7.5f;
  auto r = cross_embodiment_retrieval(items);
  ASSERT_TRUE(r.is_ok());
  EXPECT_DOUBLE_EQ(r->mean_ap, 0.9375);
}

TEST(RetrievalTest, NeverRetrievesWithinTheSameEmbodiment) {
  // within A the duplicate of a1 would be a perfect match; across embodiments it is not there
  auto items = worked_example();
  items.push_back({"A", "grasp", {1, 0}});
  items.push_back({"C", "release", {1, 0}});  // a misleading gallery
  auto r = cross_embodiment_retrieval(items);
  ASSERT_TRUE(r.is_ok());
  EXPECT_EQ(r->pairs.size(), 6u);
  for (const auto& p : r->pairs) EXPECT_NE(p.query_embodiment, p.gallery_embodiment);
  // A→C: only the release query has a positive in C, and it ranks first (the only item)
  const auto it = std::find_if(r->pairs.begin(), r->pairs.end(), [](const PairMetrics& p) {
    return p.query_embodiment == "A" && p.gallery_embodiment == "C";
  });
  ASSERT_NE(it, r->pairs.end());
  EXPECT_EQ(it->queries, 1);
  EXPECT_EQ(it->skipped, 2);
  EXPECT_DOUBLE_EQ(it->recall_at_1, 1.0);
}

TEST(RetrievalTest, AveragePrecision) {
  EXPECT_DOUBLE_EQ(average_precision({0, 1, 0, 1}), 0.5);
  EXPECT_DOUBLE_EQ(average_precision({1, 1, 0}), 1.0);
  EXPECT_DOUBLE_EQ(average_precision({0, 0}), 0.0);
}

TEST(RetrievalTest, BadInputNamesTheItem) {
  auto items = worked_example();
  items[3].feature = {0, 0};
  auto r = cross_embodiment_retrieval(items);
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("item 3 (B, release)"), std::string::npos) << r.status().message();
  items = worked_example();
  items[1].feature = {1, 2, 3};
  EXPECT_FALSE(cross_embodiment_retrieval(items).is_ok());
  EXPECT_FALSE(cross_embodiment_retrieval({{"A", "grasp", {1}}, {"A", "hold", {1}}}).is_ok());
}

TEST(RetrievalTest, LoadsJsonLines) {
  const auto path = gala::test_support::scratch_dir("ret") / "items.jsonl";
  std::ofstream(path) << "{\"embodiment\": \"A\", \"label\": \"grasp\", \"feature\": [1, 0]}\n\n"
                      << "{\"embodiment\": \"B\", \"label\": \"grasp\", \"feature\": [0.5, 0.5]}\n"
                      << "{\"embodiment\": \"B\", \"feature\": [1]}\n";
  auto items = load_retrieval_items(path.string());
  ASSERT_FALSE(items.is_ok());
  EXPECT_NE(items.status().message().find("line 4"), std::string::npos) << items.status().message();
  std::filesystem::remove(path);
}

TEST(RetrievalTest, ItemsFileRoundTripsExactly) {
  const auto path = gala::test_support::scratch_dir("ret_rt") / "items.jsonl";
  auto items = worked_example();
  items[4].feature = {0.1f, 1.0f / 3.0f};
  items[0].episode = "ep \"0\"";
  items[0].start = 7;
  ASSERT_TRUE(write_retrieval_items(path.string(), items).is_ok());
  auto back = load_retrieval_items(path.string());
  ASSERT_TRUE(back.is_ok()) << back.status().to_string();
  ASSERT_EQ(back->size(), items.size());
  for (size_t i = 0; i < items.size(); ++i) {
    EXPECT_EQ((*back)[i].embodiment, items[i].embodiment);
    EXPECT_EQ((*back)[i].label, items[i].label);
    EXPECT_EQ((*back)[i].feature, items[i].feature) << "item " << i;  // bit-exact
    EXPECT_EQ((*back)[i].episode, items[i].episode);
    EXPECT_EQ((*back)[i].start, items[i].start);
  }
  EXPECT_EQ(value_or_throw(cross_embodiment_retrieval(*back)).to_json(),
            value_or_throw(cross_embodiment_retrieval(items)).to_json());
  fs::remove(path);
}

// ---------------------------------------------------------------------------------------
// items from annotations and sidecars

struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& name)
      : path(fs::temp_directory_path() / ("gala_retrieval_test_" + std::to_string(::getpid()) + "_" + name)) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  std::string operator/(const std::string& f) const { return (path / f).string(); }
};

constexpr int kFrames = 30;
constexpr int kHorizon = 5;
const std::vector<std::string> kLabels = {"grasp", "hold", "release"};
// dataset episodes (two embodiments) and one more, only in the sidecars
const std::vector<std::string> kDatasetEpisodes = {"grip-0", "grip-1", "hand-0", "hand-1"};
const std::vector<std::string> kSidecarEpisodes = {"grip-0", "grip-1", "hand-0", "hand-1", "xhand-0"};

// label of a start frame: grasp on 0-7, hold on 8-15, release on 16-24; 25-29 have no pair
int label_at(int frame) { return frame < 8 ? 0 : frame < 16 ? 1 : 2; }

void write_dataset(const std::string& dir) {
  shard::SyntheticOptions o;
  o.num_frames = kFrames;
  o.num_points = 32;
  auto w = value_or_throw(shard::DatasetWriter::create(dir));
  for (const auto& id : kDatasetEpisodes)
    throw_if_error(
        w.add(id[0] == 'g' ? shard::synthetic_gripper_episode(id, o) : shard::synthetic_hand_episode(id, o)));
  throw_if_error(w.finish().status());
}

// geometric: 2 codes per frame over K = 6, row k of the codebook = (1, k, k²); a pair with
// label l has codes (2l, 2l + 1). visual: 1 code over K = 3, row k = (k + 1, -0.5); label l
// has code l. `shuffled`: the hand and xhand episodes encode label l as label (l + 1) mod 3.
pairs::LatentCodes geometric_codes(bool shuffled = false, bool codebook = true) {
  pairs::LatentCodes c;
  c.codes_per_frame = 2;
  c.codebook_size = 6;
  c.horizon = kHorizon;
  c.description = {{"branch", "geometric"}, {"code_dim", 3}};
  if (codebook) {
    auto& cb = c.description["codebook"] = nlohmann::json::array();
    for (int k = 0; k < 6; ++k) cb.push_back({1.0, double(k), double(k * k)});
  }
  for (const auto& id : kSidecarEpisodes) {
    const size_t e = c.add_episode(id, kFrames);
    const int shift = shuffled && id[0] != 'g' ? 1 : 0;
    for (int s = 0; s + kHorizon < kFrames; ++s) {
      const int l = (label_at(s) + shift) % 3;
      c.at(e, s)[0] = 2 * l;
      c.at(e, s)[1] = 2 * l + 1;
    }
  }
  return c;
}

pairs::LatentCodes visual_codes(bool shuffled = false) {
  pairs::LatentCodes c;
  c.codes_per_frame = 1;
  c.codebook_size = 3;
  c.horizon = kHorizon;
  c.description = {{"branch", "visual"}, {"code_dim", 2}};
  auto& cb = c.description["codebook"] = nlohmann::json::array();
  for (int k = 0; k < 3; ++k) cb.push_back({double(k + 1), -0.5});
  for (const auto& id : kSidecarEpisodes) {
    const size_t e = c.add_episode(id, kFrames);
    const int shift = shuffled && id[0] != 'g' ? 1 : 0;
    for (int s = 0; s + kHorizon < kFrames; ++s) c.at(e, s)[0] = (label_at(s) + shift) % 3;
  }
  return c;
}

LatentSource source(pairs::LatentCodes c, const std::string& name) {
  return value_or_throw(make_latent_source(std::move(c), name));
}

// three annotations per episode: grasp at 3, hold at 11, release at 19; the xhand episode
// (not in the dataset) names its embodiment
std::string annotations_text() {
  std::string t;
  for (const auto& id : kSidecarEpisodes)
    for (int l = 0; l < 3; ++l)
      t += fmt::format("{{\"episode\": \"{}\", \"start\": {}, \"label\": \"{}\"{}}}\n", id, 3 + 8 * l,
                       kLabels[size_t(l)], id[0] == 'x' ? ", \"embodiment\": \"xhand\"" : "");
  return t;
}

std::vector<RetrievalAnnotation> annotations_in(const std::string& text, const std::string& path) {
  throw_if_error(write_file_atomic(path, text));
  return value_or_throw(load_retrieval_annotations(path));
}

TEST(RetrievalItemsTest, FeatureIsTheConcatenatedCodebookRows) {
  TempDir tmp("feature");
  write_dataset(tmp / "data");
  const auto ds = value_or_throw(shard::Dataset::open(tmp / "data"));
  const auto ann = annotations_in(annotations_text(), tmp / "a.jsonl");
  ASSERT_EQ(ann.size(), 15u);
  const std::vector<LatentSource> both = {source(geometric_codes(), "geo.glc"), source(visual_codes(), "vis.glc")};
  auto items = build_retrieval_items(ann, both, &ds, tmp / "a.jsonl");
  ASSERT_TRUE(items.is_ok()) << items.status().to_string();
  ASSERT_EQ(items->size(), 15u);
  // line 11: hand-1, start 11, hold → geometric codes 2, 3 → rows (1,2,4), (1,3,9); visual code 1 → (2, -0.5)
  const RetrievalItem& it = (*items)[10];
  EXPECT_EQ(ann[10].line, 11);
  EXPECT_EQ(it.episode, "hand-1");
  EXPECT_EQ(it.start, 11);
  EXPECT_EQ(it.label, "hold");
  EXPECT_EQ(it.feature, (std::vector<float>{1, 2, 4, 1, 3, 9, 2, -0.5f}));
  // sidecars in the other order: the visual block first
  auto swapped = value_or_throw(build_retrieval_items(ann, {both[1], both[0]}, &ds));
  EXPECT_EQ(swapped[10].feature, (std::vector<float>{2, -0.5f, 1, 2, 4, 1, 3, 9}));
  // a sidecar without a codebook: one-hot of each code (2 codes × K = 6)
  auto hot = value_or_throw(build_retrieval_items(ann, {source(geometric_codes(false, false), "hot.glc")}, &ds));
  std::vector<float> expected(12, 0.f);
  expected[2] = expected[6 + 3] = 1.f;
  EXPECT_EQ(hot[10].feature, expected);
  // an annotated goal equal to start + H is accepted
  auto with_goal =
      annotations_in("{\"episode\": \"grip-0\", \"start\": 4, \"goal\": 9, \"label\": \"grasp\"}\n", tmp / "g.jsonl");
  ASSERT_TRUE(with_goal[0].goal.has_value());
  auto g = value_or_throw(build_retrieval_items(with_goal, both, &ds));
  EXPECT_EQ(g[0].feature, (std::vector<float>{1, 0, 0, 1, 1, 1, 1, -0.5f}));
}

TEST(RetrievalItemsTest, EmbodimentsComeFromTheDatasetUnlessAnnotated) {
  TempDir tmp("embodiment");
  write_dataset(tmp / "data");
  const auto ds = value_or_throw(shard::Dataset::open(tmp / "data"));
  auto ann = annotations_in(annotations_text(), tmp / "a.jsonl");
  const std::vector<LatentSource> geo = {source(geometric_codes(), "geo.glc")};
  const auto items = value_or_throw(build_retrieval_items(ann, geo, &ds));
  for (const auto& it : items) {
    const std::string want = it.episode[0] == 'g'   ? "synthetic_gripper"
                             : it.episode[0] == 'h' ? "synthetic_hand"
                                                    : "xhand";
    EXPECT_EQ(it.embodiment, want) << it.episode;
  }
  // the annotation wins over the dataset
  ann[0].embodiment = "relabelled";
  EXPECT_EQ(value_or_throw(build_retrieval_items(ann, geo, &ds))[0].embodiment, "relabelled");
  // without a dataset every line must name its embodiment
  auto r = build_retrieval_items(ann, geo, nullptr, tmp / "a.jsonl");
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("line 2: no embodiment"), std::string::npos) << r.status().to_string();
  EXPECT_EQ(r.status().where().path, tmp / "a.jsonl");
  for (auto& a : ann) a.embodiment = "e-" + a.episode.substr(0, 4);
  EXPECT_TRUE(build_retrieval_items(ann, geo, nullptr).is_ok());
}

TEST(RetrievalItemsTest, CodesThatFollowLabelsRetrievePerfectlyAndShuffledOnesDoNot) {
  TempDir tmp("layout");
  write_dataset(tmp / "data");
  const auto ds = value_or_throw(shard::Dataset::open(tmp / "data"));
  const auto ann = annotations_in(annotations_text(), tmp / "a.jsonl");
  for (const bool with_visual : {false, true}) {
    std::vector<LatentSource> aligned = {source(geometric_codes(), "geo.glc")};
    std::vector<LatentSource> shuffled = {source(geometric_codes(true), "geo.glc")};
    if (with_visual) {
      aligned.push_back(source(visual_codes(), "vis.glc"));
      shuffled.push_back(source(visual_codes(true), "vis.glc"));
    }
    const auto good =
        value_or_throw(cross_embodiment_retrieval(value_or_throw(build_retrieval_items(ann, aligned, &ds))));
    EXPECT_EQ(good.pairs.size(), 6u);  // 3 embodiments, directed pairs
    EXPECT_DOUBLE_EQ(good.recall_at_1, 1.0);
    EXPECT_DOUBLE_EQ(good.mean_ap, 1.0);
    const auto bad =
        value_or_throw(cross_embodiment_retrieval(value_or_throw(build_retrieval_items(ann, shuffled, &ds))));
    EXPECT_LT(bad.recall_at_1, 1.0);
    // gripper ↔ hand pairs are now all wrong at rank 1; hand ↔ xhand still agree
    for (const auto& p : bad.pairs) {
      const bool mixed = (p.query_embodiment == "synthetic_gripper") != (p.gallery_embodiment == "synthetic_gripper");
      EXPECT_DOUBLE_EQ(p.recall_at_1, mixed ? 0.0 : 1.0) << p.query_embodiment << " -> " << p.gallery_embodiment;
    }
  }
}

TEST(RetrievalItemsTest, ErrorsNameTheAnnotationLine) {
  TempDir tmp("errors");
  write_dataset(tmp / "data");
  const auto ds = value_or_throw(shard::Dataset::open(tmp / "data"));
  const std::string good = "{\"episode\": \"grip-0\", \"start\": 3, \"label\": \"grasp\"}\n\n";  // lines 1, 2
  const std::vector<LatentSource> both = {source(geometric_codes(), "geo.glc"), source(visual_codes(), "vis.glc")};
  // the error of a file whose line 3 is `bad`
  const auto error_of = [&](const std::string& bad, const std::vector<LatentSource>& sources = {}) -> Status {
    const std::string path = tmp / "a.jsonl";
    throw_if_error(write_file_atomic(path, good + bad + "\n"));
    auto ann = load_retrieval_annotations(path);
    if (!ann.is_ok()) return ann.status();
    return build_retrieval_items(*ann, sources.empty() ? both : sources, &ds, path).status();
  };
  const auto expect_error = [&](const Status& s, const std::string& text) {
    EXPECT_FALSE(s.is_ok()) << text;
    EXPECT_NE(s.to_string().find(text), std::string::npos) << s.to_string();
    EXPECT_NE(s.to_string().find(tmp / "a.jsonl"), std::string::npos) << s.to_string();
  };

  expect_error(error_of("{\"episode\": \"nope\", \"start\": 3, \"label\": \"grasp\"}"),
               "line 3: episode 'nope' is not in latent-code file geo.glc");
  expect_error(error_of("{\"episode\": \"grip-1\", \"start\": 30, \"label\": \"grasp\"}"),
               "line 3: start 30 is outside episode 'grip-1' (frames 0 to 29)");
  expect_error(error_of("{\"episode\": \"grip-1\", \"start\": -1, \"label\": \"grasp\"}"),
               "line 3: start -1 is outside episode 'grip-1'");
  expect_error(error_of("{\"episode\": \"grip-1\", \"start\": 27, \"label\": \"grasp\"}"),
               "line 3: latent-code file geo.glc has no codes for episode 'grip-1' at start 27 (-1: no pair there, "
               "start + horizon 32 is past the episode's last frame 29)");
  pairs::LatentCodes holey = visual_codes();
  holey.at(3, 12)[0] = pairs::kNoCode;  // hand-1, frame 12
  expect_error(
      error_of("{\"episode\": \"hand-1\", \"start\": 12, \"label\": \"hold\"}", {both[0], source(holey, "vis.glc")}),
      "line 3: latent-code file vis.glc has no codes for episode 'hand-1' at start 12 (-1: no pair there, "
      "nothing valid at both ends)");
  expect_error(error_of("{\"episode\": \"grip-1\", \"start\": 3, \"goal\": 18, \"label\": \"grasp\"}"),
               "line 3: goal 18 is not start + horizon = 3 + 5 = 8");
  pairs::LatentCodes mixed = geometric_codes();
  mixed.at(1, 4)[1] = pairs::kNoCode;
  expect_error(error_of("{\"episode\": \"grip-1\", \"start\": 4, \"label\": \"grasp\"}", {source(mixed, "geo.glc")}),
               "line 3: the row of episode 'grip-1' frame 4 in geo.glc mixes codes and -1");
  pairs::LatentCodes big = geometric_codes();
  big.at(1, 4)[0] = 6;
  const Status s = error_of("{\"episode\": \"grip-1\", \"start\": 4, \"label\": \"grasp\"}", {source(big, "geo.glc")});
  expect_error(s, "line 3: code 6 of episode 'grip-1' frame 4 in geo.glc is outside [0, 6)");
  EXPECT_EQ(s.code(), StatusCode::kDataLoss);
  // embodiment: the episode is not in the dataset and the line names none
  expect_error(error_of("{\"episode\": \"xhand-0\", \"start\": 3, \"label\": \"grasp\"}"),
               "line 3: episode 'xhand-0' is not in the dataset and the line gives no \"embodiment\"");
  // frame counts that disagree between the dataset and the sidecars
  pairs::LatentCodes longer;
  longer.codes_per_frame = 1;
  longer.codebook_size = 2;
  longer.horizon = kHorizon;
  for (const auto& id : kSidecarEpisodes) {
    const size_t e = longer.add_episode(id, kFrames + 1);
    for (int f = 0; f < kFrames + 1 - kHorizon; ++f) longer.at(e, f)[0] = 1;
  }
  // (the first line already meets the mismatch)
  expect_error(error_of("{\"episode\": \"grip-1\", \"start\": 4, \"label\": \"grasp\"}", {source(longer, "long.glc")}),
               "line 1: episode 'grip-0' has 30 frames in the dataset but 31 in latent-code file long.glc");

  // the reader: missing keys, wrong types, bad JSON
  expect_error(error_of("{\"episode\": \"grip-1\", \"start\": 4}"), "line 3: \"label\" is missing");
  expect_error(error_of("{\"episode\": \"grip-1\", \"start\": \"4\", \"label\": \"grasp\"}"),
               "line 3: \"start\" (the start frame) is missing or not an integer");
  expect_error(error_of("{\"episode\": \"grip-1\", \"start\": 4.5, \"label\": \"grasp\"}"), "line 3: \"start\"");
  expect_error(error_of("{\"start\": 4, \"label\": \"grasp\"}"), "line 3: \"episode\"");
  expect_error(error_of("{\"episode\": \"grip-1\", \"start\": 4, \"label\": \"grasp\", \"goal\": null}"),
               "line 3: \"goal\" is not an integer frame");
  expect_error(error_of("{\"episode\": \"grip-1\", \"start\": 4, \"label\": \"grasp\", \"embodiment\": 3}"),
               "line 3: \"embodiment\" is not a non-empty string");
  expect_error(error_of("{\"episode\": \"grip-1\""), "line 3: ");
  expect_error(error_of("[1, 2]"), "line 3: an annotation is a JSON object");

  // sidecars that disagree: horizons, episode lists (file-level, naming both files)
  const auto ann = annotations_in(good, tmp / "a.jsonl");
  pairs::LatentCodes h6 = visual_codes();
  h6.horizon = 6;
  auto r = build_retrieval_items(ann, {both[0], source(h6, "vis.glc")}, &ds);
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("horizon mismatch: vis.glc has horizon 6, geo.glc has 5"), std::string::npos)
      << r.status().to_string();
  pairs::LatentCodes fewer;
  fewer.codes_per_frame = 1;
  fewer.codebook_size = 3;
  fewer.horizon = kHorizon;
  for (size_t i = 0; i + 1 < kSidecarEpisodes.size(); ++i) fewer.add_episode(kSidecarEpisodes[i], kFrames);
  r = build_retrieval_items(ann, {both[0], source(fewer, "vis.glc")}, &ds);
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("latent-code files geo.glc and vis.glc hold different episodes: 'xhand-0' is in "
                                      "geo.glc but not in vis.glc"),
            std::string::npos)
      << r.status().to_string();
  pairs::LatentCodes more = visual_codes();
  more.add_episode("extra", 3);
  r = build_retrieval_items(ann, {both[0], source(more, "vis.glc")}, &ds);
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("'extra' is in vis.glc but not in geo.glc"), std::string::npos)
      << r.status().to_string();
  pairs::LatentCodes shorter = visual_codes();
  shorter.episode_frames[4] -= 1;
  shorter.codes.resize(shorter.codes.size() - 1);
  r = build_retrieval_items(ann, {both[0], source(shorter, "vis.glc")}, &ds);
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("'xhand-0' has 30 frames in geo.glc but 29 in vis.glc"), std::string::npos)
      << r.status().to_string();
  // nothing to build from
  EXPECT_FALSE(build_retrieval_items(ann, {}, &ds).is_ok());
  EXPECT_FALSE(build_retrieval_items({}, both, &ds).is_ok());
}

// ---------------------------------------------------------------------------------------
// items from feature files: transitions of any span

// rows per episode of kSidecarEpisodes: grasp 3 → 9, hold 11 → 25, release 19 → 21
// (spans 6, 14, 2), each the unit vector of its label plus 0.01 · episode ordinal in the
// last value; (3 → 4) is a decoy with the release vector; (3 → 8) is the pair
// (s, s + H) of the codes' horizon 5, value (7, 7, 7)
constexpr int kSpanStart[3] = {3, 11, 19}, kSpanGoal[3] = {9, 25, 21};
pairs::FeatureTable span_features(std::optional<int> horizon = std::nullopt) {
  pairs::FeatureTable t;
  t.episodes = kSidecarEpisodes;
  t.dim = 3;
  t.description = {{"method", "test"}};
  if (horizon) t.description["horizon"] = *horizon;
  for (int e = 0; e < int(t.episodes.size()); ++e) {
    for (int l = 0; l < 3; ++l) {
      t.keys.push_back({e, kSpanStart[l], kSpanGoal[l]});
      std::vector<float> v(3, 0.f);
      v[size_t(l)] = 1.f;
      v[2] += 0.01f * float(e);
      t.values.insert(t.values.end(), v.begin(), v.end());
    }
    t.keys.push_back({e, 3, 4});
    t.values.insert(t.values.end(), {0.f, 0.f, 1.f});
    t.keys.push_back({e, 3, 8});
    t.values.insert(t.values.end(), {7.f, 7.f, 7.f});
  }
  return t;
}

// the annotations of annotations_text() with the goals of span_features()
std::string span_annotations_text() {
  std::string t;
  for (const auto& id : kSidecarEpisodes)
    for (int l = 0; l < 3; ++l)
      t += fmt::format("{{\"episode\": \"{}\", \"start\": {}, \"goal\": {}, \"label\": \"{}\", \"side\": \"right\", "
                       "\"annotator\": \"x\"{}}}\n",
                       id, kSpanStart[l], kSpanGoal[l], kLabels[size_t(l)],
                       id[0] == 'x' ? ", \"embodiment\": \"xhand\"" : "");
  return t;
}

FeatureSource feature_source(pairs::FeatureTable t, const std::string& name) {
  return value_or_throw(make_feature_source(std::move(t), name));
}

TEST(RetrievalItemsTest, FeatureFilesTakeTheRowOfExactlyTheAnnotatedTransition) {
  TempDir tmp("spans");
  write_dataset(tmp / "data");
  const auto ds = value_or_throw(shard::Dataset::open(tmp / "data"));
  const auto ann = annotations_in(span_annotations_text(), tmp / "a.jsonl");
  ASSERT_EQ(ann.size(), 15u);
  EXPECT_EQ(ann[0].side, "right");
  const std::vector<FeatureSource> feat = {feature_source(span_features(), "feat.glf")};
  const auto items = value_or_throw(build_retrieval_items(ann, {}, feat, &ds, tmp / "a.jsonl"));
  ASSERT_EQ(items.size(), 15u);
  // line 11: hand-1 (ordinal 3), hold 11 → 25: (0, 1, 0.03)
  EXPECT_EQ(items[10].episode, "hand-1");
  EXPECT_EQ(items[10].start, 11);
  EXPECT_EQ(items[10].goal, 25);
  EXPECT_EQ(items[10].feature, (std::vector<float>{0, 1, 0.03f}));
  EXPECT_EQ(items[10].embodiment, "synthetic_hand");
  EXPECT_EQ(items[10].embodiment_kind, "human_hand");
  EXPECT_EQ(items[0].embodiment_kind, "gripper");
  EXPECT_EQ(items[14].embodiment, "xhand");  // not in the dataset: no kind
  EXPECT_EQ(items[14].embodiment_kind, "");
  // features that follow the labels retrieve perfectly on both tracks; the robot-only
  // track drops the six synthetic_hand items (kind human_hand from the dataset)
  const auto all = value_or_throw(cross_embodiment_retrieval(items));
  EXPECT_EQ(all.pairs.size(), 6u);
  EXPECT_DOUBLE_EQ(all.mean_ap, 1.0);
  RetrievalOptions robot;
  robot.track = RetrievalTrack::kRobotOnly;
  const auto ro = value_or_throw(cross_embodiment_retrieval(items, robot));
  EXPECT_EQ(ro.dropped_human, 6);
  EXPECT_EQ(ro.embodiments, (std::vector<std::string>{"synthetic_gripper", "xhand"}));
  EXPECT_DOUBLE_EQ(ro.recall_at_1, 1.0);
  // the same start with another goal is another row: the decoy 3 → 4
  auto decoy = annotations_in("{\"episode\": \"grip-1\", \"start\": 3, \"goal\": 4, \"label\": \"grasp\"}\n",
                              tmp / "d.jsonl");
  EXPECT_EQ(value_or_throw(build_retrieval_items(decoy, {}, feat, &ds))[0].feature, (std::vector<float>{0, 0, 1}));
  // no goal: start + the dense file's horizon (6: grasp 3 → 9, 0.01 · ordinal 1)
  auto no_goal = annotations_in("{\"episode\": \"grip-1\", \"start\": 3, \"label\": \"grasp\"}\n", tmp / "n.jsonl");
  const auto dense = feature_source(span_features(6), "dense.glf");
  const auto g = value_or_throw(build_retrieval_items(no_goal, {}, {dense}, &ds));
  EXPECT_EQ(g[0].goal, 9);
  EXPECT_EQ(g[0].feature, (std::vector<float>{1, 0, 0.01f}));
  // with codes (horizon 5) the goal is s + 5 and the feature row (3 → 8) follows the code blocks
  const auto both = value_or_throw(build_retrieval_items(no_goal, {source(geometric_codes(), "geo.glc")}, feat, &ds));
  EXPECT_EQ(both[0].goal, 8);
  EXPECT_EQ(both[0].feature, (std::vector<float>{1, 0, 0, 1, 1, 1, 7, 7, 7}));
}

TEST(RetrievalItemsTest, FeatureFileErrorsNameTheLineAndTheFile) {
  TempDir tmp("span_errors");
  write_dataset(tmp / "data");
  const auto ds = value_or_throw(shard::Dataset::open(tmp / "data"));
  const std::vector<FeatureSource> feat = {feature_source(span_features(), "feat.glf")};
  const auto error_of = [&](const std::string& line, const std::vector<LatentSource>& codes = {},
                            const std::vector<FeatureSource>& features = {}) -> Status {
    const std::string path = tmp / "a.jsonl";
    throw_if_error(write_file_atomic(path, line + "\n"));
    auto ann = load_retrieval_annotations(path);
    if (!ann.is_ok()) return ann.status();
    return build_retrieval_items(*ann, codes, features.empty() ? feat : features, &ds, path).status();
  };
  const auto expect_error = [&](const Status& s, const std::string& text) {
    EXPECT_FALSE(s.is_ok()) << text;
    EXPECT_NE(s.to_string().find(text), std::string::npos) << s.to_string();
  };
  const Status missing = error_of("{\"episode\": \"grip-0\", \"start\": 3, \"goal\": 10, \"label\": \"grasp\"}");
  expect_error(missing, "line 1: feature file feat.glf has no row for episode 'grip-0' start 3 goal 10");
  EXPECT_EQ(missing.where().path, tmp / "a.jsonl");
  EXPECT_EQ(missing.code(), StatusCode::kNotFound);
  expect_error(error_of("{\"episode\": \"grip-0\", \"start\": 3, \"label\": \"grasp\"}"),
               "line 1: no goal: the line gives no \"goal\" and feature file feat.glf has no horizon "
               "(description.horizon)");
  expect_error(error_of("{\"episode\": \"grip-0\", \"start\": 3, \"goal\": 3, \"label\": \"grasp\"}"),
               "line 1: goal 3 is not after start 3");
  expect_error(error_of("{\"episode\": \"grip-0\", \"start\": -2, \"goal\": 3, \"label\": \"grasp\"}"),
               "line 1: start -2 is negative");
  expect_error(error_of("{\"episode\": \"grip-0\", \"start\": 3, \"goal\": 30, \"label\": \"grasp\"}"),
               "line 1: goal 30 is outside episode 'grip-0' (frames 0 to 29)");
  expect_error(error_of("{\"episode\": \"grip-0\", \"start\": 3, \"label\": \"grasp\", \"side\": \"up\"}"),
               "line 1: \"side\" is not \"left\" or \"right\"");
  // a dense file whose horizon is not the codes'
  expect_error(error_of("{\"episode\": \"grip-0\", \"start\": 3, \"label\": \"grasp\"}",
                        {source(geometric_codes(), "geo.glc")}, {feature_source(span_features(6), "dense.glf")}),
               "horizon mismatch: dense.glf has horizon 6, geo.glc has 5");
  // a bad description key of a feature file
  pairs::FeatureTable t = span_features();
  t.description["horizon"] = "six";
  const auto bad = make_feature_source(t, "bad.glf");
  ASSERT_FALSE(bad.is_ok());
  EXPECT_EQ(bad.status().where().field, "description.horizon");
  EXPECT_FALSE(build_retrieval_items(annotations_in(span_annotations_text(), tmp / "b.jsonl"), {}, {}, &ds).is_ok());
}

// ---------------------------------------------------------------------------------------
// the tool

TEST(RetrievalCliTest, BothInputFormsGiveTheSameReport) {
  TempDir tmp("cli");
  write_dataset(tmp / "data");
  throw_if_error(pairs::write_latent_codes(tmp / "geo.glc", geometric_codes(true)));
  throw_if_error(pairs::write_latent_codes(tmp / "vis.glc", visual_codes()));
  throw_if_error(write_file_atomic(tmp / "a.jsonl", annotations_text()));
  const std::string built = "gala-retrieval --annotations " + tmp / "a.jsonl" + " --codes " + tmp / "geo.glc" +
                            " --codes " + tmp / "vis.glc" + " --dataset " + tmp / "data" + " -k 3";

  auto a = test_support::run_tool(built + " --write-items " + tmp / "items.jsonl");
  ASSERT_EQ(a.code, 0) << a.out;
  EXPECT_NE(a.out.find("macro average"), std::string::npos) << a.out;
  EXPECT_NE(a.out.find("synthetic_gripper"), std::string::npos) << a.out;
  auto b = test_support::run_tool("gala-retrieval " + tmp / "items.jsonl" + " -k 3");
  ASSERT_EQ(b.code, 0) << b.out;
  EXPECT_EQ(a.out, b.out);
  a = test_support::run_tool(built + " --json");
  b = test_support::run_tool("gala-retrieval " + tmp / "items.jsonl" + " -k 3 --json");
  ASSERT_EQ(a.code, 0) << a.out;
  EXPECT_EQ(a.out, b.out);
  EXPECT_EQ(nlohmann::json::parse(a.out)["k"], 3);
  // the written items are the ones the library builds
  const auto items = value_or_throw(load_retrieval_items(tmp / "items.jsonl"));
  ASSERT_EQ(items.size(), 15u);
  EXPECT_EQ(items[10].episode, "hand-1");
  EXPECT_EQ(items[10].start, 11);
  EXPECT_EQ(items[10].embodiment, "synthetic_hand");
  EXPECT_EQ(items[10].feature, (std::vector<float>{1, 4, 16, 1, 5, 25, 2, -0.5f}));  // shuffled geometric: hold → 4, 5

  // usage: exactly one input form
  auto r = test_support::run_tool("gala-retrieval");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("gala-retrieval: error: give exactly one input"), std::string::npos) << r.out;
  r = test_support::run_tool("gala-retrieval " + tmp / "items.jsonl" + " --annotations " + tmp / "a.jsonl" +
                             " --codes " + tmp / "geo.glc");
  EXPECT_EQ(r.code, 2) << r.out;
  r = test_support::run_tool("gala-retrieval --annotations " + tmp / "a.jsonl");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("--annotations needs at least one --codes"), std::string::npos) << r.out;
  r = test_support::run_tool("gala-retrieval " + tmp / "items.jsonl" + " --codes " + tmp / "geo.glc");
  EXPECT_EQ(r.code, 2) << r.out;
  // bad input: exit 1, the line named
  throw_if_error(write_file_atomic(tmp / "bad.jsonl",
                                   "{\"episode\": \"grip-0\", \"start\": 3, \"label\": \"grasp\"}\n"
                                   "{\"episode\": \"grip-0\", \"start\": 40, \"label\": \"grasp\"}\n"));
  r = test_support::run_tool("gala-retrieval --annotations " + tmp / "bad.jsonl" + " --codes " + tmp / "geo.glc" +
                             " --dataset " + tmp / "data");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("gala-retrieval: error: line 2: start 40 is outside episode 'grip-0'"), std::string::npos)
      << r.out;
}

TEST(RetrievalCliTest, FeatureFilesAndTheRobotOnlyTrack) {
  TempDir tmp("cli_features");
  write_dataset(tmp / "data");
  throw_if_error(pairs::write_features(tmp / "feat.glf", span_features()));
  throw_if_error(write_file_atomic(tmp / "a.jsonl", span_annotations_text()));
  const std::string base = "gala-retrieval --annotations " + tmp / "a.jsonl" + " --features " + tmp / "feat.glf" +
                           " --dataset " + tmp / "data";
  auto a = test_support::run_tool(base + " --track robot-only --json --write-items " + tmp / "items.jsonl");
  ASSERT_EQ(a.code, 0) << a.out;
  const auto j = nlohmann::json::parse(a.out);
  EXPECT_EQ(j["track"], "robot-only");
  EXPECT_EQ(j["dropped_human"], 6);
  EXPECT_EQ(j["embodiments"], (nlohmann::json{"synthetic_gripper", "xhand"}));
  ASSERT_EQ(j["pairs"].size(), 2u);
  EXPECT_EQ(j["pairs"][0]["query"], "synthetic_gripper");
  EXPECT_DOUBLE_EQ(j["pairs"][0]["mean_ap"].get<double>(), 1.0);
  // the items file keeps goal and kind, so the track gives the same report from it
  const auto items = value_or_throw(load_retrieval_items(tmp / "items.jsonl"));
  EXPECT_EQ(items[10].goal, 25);
  EXPECT_EQ(items[10].embodiment_kind, "human_hand");
  auto b = test_support::run_tool("gala-retrieval " + tmp / "items.jsonl" + " --track robot-only --json");
  ASSERT_EQ(b.code, 0) << b.out;
  EXPECT_EQ(a.out, b.out);
  // the text report names the track
  a = test_support::run_tool(base);
  ASSERT_EQ(a.code, 0) << a.out;
  EXPECT_NE(a.out.find("track all: 15 items over 3 embodiments"), std::string::npos) << a.out;
  // --human-embodiment applies where no kind is known: the xhand items go too
  a = test_support::run_tool(base + " --track robot-only --human-embodiment xhand");
  EXPECT_EQ(a.code, 1) << a.out;
  EXPECT_NE(a.out.find("the robot-only track keeps synthetic_gripper (9 human items dropped)"), std::string::npos)
      << a.out;
  // usage
  auto r = test_support::run_tool(base + " --track robots");
  EXPECT_EQ(r.code, 2) << r.out;
  r = test_support::run_tool("gala-retrieval " + tmp / "items.jsonl" + " --features " + tmp / "feat.glf");
  EXPECT_EQ(r.code, 2) << r.out;
  // a missing row: exit 1, line and file named
  throw_if_error(write_file_atomic(tmp / "m.jsonl", "{\"episode\": \"grip-0\", \"start\": 2, \"goal\": 9, "
                                                    "\"label\": \"grasp\"}\n"));
  r = test_support::run_tool("gala-retrieval --annotations " + tmp / "m.jsonl" + " --features " + tmp / "feat.glf" +
                             " --dataset " + tmp / "data");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("gala-retrieval: error: line 1: feature file " + tmp / "feat.glf" +
                       " has no row for episode 'grip-0' start 2 goal 9"),
            std::string::npos)
      << r.out;
}

}  // namespace
}  // namespace gala::eval
